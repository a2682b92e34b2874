// Run with `mpirun -n 2` (ctest label mpi): the 2D solver distributed over the ranks gives the
// field one rank gives, to solver tolerance, for Newton, the pseudo-time march and the
// anti-plane velocity. Every rank runs every test (the solves are collective).
#include <gtest/gtest.h>

#include <mpi.h>

#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

// Both solves stop at max|R| <= 1e-11 with different Krylov histories: the fields differ by
// about the conditioning times that, ~1e-10 relative here.
constexpr double kRankAgreement = 1e-8;

int world_size() {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized)
    (void)solve_scene2d(test2d::scene_from(test2d::step_scene(5, 5)));  // starts PETSc (and MPI)
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

void expect_same_field(const Scene2D& scene) {
  const Solution2D distributed = solve_scene2d(scene, true);
  const Solution2D alone = solve_scene2d(scene, false);
  ASSERT_EQ(distributed.status, Status2D::Flowing) << distributed.message;
  ASSERT_EQ(alone.status, Status2D::Flowing) << alone.message;
  EXPECT_EQ(distributed.ranks, world_size());
  EXPECT_EQ(alone.ranks, 1);
  const double e = test2d::max_relative_difference(distributed.I, alone.I);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf("[ measured ] %d ranks vs 1: max relative difference in I = %.2e\n", world_size(), e);
  EXPECT_LT(e, kRankAgreement);
  if (!alone.u.empty()) {
    double umax = 0, e = 0;
    for (std::size_t k = 0; k < alone.u.size(); ++k)
      umax = std::max(umax, std::fabs(alone.u[k])), e = std::max(e, std::fabs(alone.u[k] - distributed.u[k]));
    EXPECT_LT(e, kRankAgreement * umax);
  }
}

TEST(Mpi, RunsOnSeveralRanks) { EXPECT_GE(world_size(), 2) << "run this test with mpirun -n 2"; }

TEST(Mpi, NewtonFieldIndependentOfRankCount) {
  expect_same_field(test2d::scene_from(test2d::step_scene(97, 61)));
}

TEST(Mpi, PseudoTimeFieldIndependentOfRankCount) {
  expect_same_field(test2d::scene_from(test2d::step_scene(65, 33, "[solver]\npseudo_time='always'\n")));
}

TEST(Mpi, GeometricMultigridAndVelocity) {
  expect_same_field(test2d::scene_from(test2d::step_scene(65, 65, "[solver]\npreconditioner='mg'\n")));
  expect_same_field(
      test2d::scene_from(std::string(test2d::kFrictional) +
                         "[field2d]\nL_x=20\nL_z=30\nmu_a='mu_c*(1.2 - 0.4*z/L_z + 0.1*sin(2*pi*x/L_x))'\n"
                         "velocity='antiplane'\ndirection='pi/2 + 0.2*sin(2*pi*x/L_x)'\n"
                         "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
                         "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='neumann'\n"
                         "[grid]\nn_x=40\nn_z=61\n"));
}

// Rediscretised coarse operators (docs/numerics.md#coarse-operators): each rank assembles its
// patch of every coarse DMDA's Jacobian.
TEST(Mpi, RediscretisedMultigridIndependentOfRankCount) {
  expect_same_field(
      test2d::scene_from(test2d::step_scene(128, 65, "[solver]\ncoarse_operators='rediscretised'\n")));
}

// A sweep's kept objects on the ranks (Solver2DContext, docs/sweeps.md#field2d): the warm value
// solved through the context is the one solved without it, bit for bit, on every rank.
TEST(Mpi, KeptSolverObjectsGiveTheSameSweep) {
  std::string text = test2d::step_scene(65, 33);
  const Scene2D first = test2d::scene_from(text);
  text.replace(text.find("I='0.05*"), 8, "I='0.055*");  // the bottom side's I, 10 % up
  const Scene2D second = test2d::scene_from(text);
  Solver2DContext context;
  const Solution2D a = solve_scene2d(first, true, nullptr, &context);
  ASSERT_EQ(a.status, Status2D::Flowing) << a.message;
  const Solution2D kept = solve_scene2d(second, true, &a.s, &context);
  const Solution2D fresh = solve_scene2d(second, true, &a.s);
  ASSERT_EQ(kept.status, Status2D::Flowing) << kept.message;
  EXPECT_EQ(kept.method, "warm+newton");
  EXPECT_EQ(context.reused, 1);
  EXPECT_EQ(kept.newton.linear_iterations, fresh.newton.linear_iterations);
  EXPECT_EQ(kept.s, fresh.s);
  EXPECT_GT(test2d::max_relative_difference(a.I, kept.I), 1e-4);  // the two values differ
}

// The coupled split-bottom flow (NGF) on the ranks against the one-rank field, as
// max |d omega| / Omega.
double coupled_rank_difference(int n_r, int n_z, const char* finest_linear) {
  ParamReader p = ParamReader::from_string(
      fmt::format("[scene]\ngeometry = \"split_bottom\"\n[rheology]\nmodel = \"ngf\"\nA = 0.48\nmu_s = "
                  "0.3819\nb = 0.9377\n[split_bottom]\nR_s = 20\nR = 30\nH = 8\nOmega = 0.01\n[grid]\nn_r = "
                  "{}\nn_z = {}\n",
                  n_r, n_z),
      "<mpi test>");
  const FlowScene scene = read_flow2d(p);
  p.finish();
  const FlowSolution distributed = solve_flow2d(scene, true), alone = solve_flow2d(scene, false);
  EXPECT_TRUE(distributed.converged) << distributed.message;
  EXPECT_TRUE(alone.converged) << alone.message;
  EXPECT_EQ(distributed.ranks, world_size());
  EXPECT_EQ(distributed.levels.back().linear, finest_linear);
  EXPECT_EQ(alone.levels.back().linear, finest_linear);
  double e = 0;
  for (std::size_t k = 0; k < alone.v.size(); ++k)
    e = std::max(e, std::fabs(alone.v[k] - distributed.v[k]) / scene.Omega);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf("[ measured ] coupled flow %d x %d, %d ranks vs 1: max |d omega|/Omega = %.2e\n", n_r, n_z,
                world_size(), e);
  return e;
}

// LU on every level (960 cells): MUMPS factorises the same matrices, so the two agree to the
// solver's tolerance.
TEST(Mpi, CoupledSplitBottomIndependentOfRankCount) {
  EXPECT_LT(coupled_rank_difference(60, 16, "lu"), 1e-10);
}

// The finest level (8192 cells) solved iteratively with inexact Newton steps
// (docs/numerics.md#coupled-flows): the Krylov histories differ between the rank counts, the
// answers only by the solver's tolerance.
TEST(Mpi, CoupledIterativeLevelIndependentOfRankCount) {
  EXPECT_LT(coupled_rank_difference(128, 64, "iterative"), 1e-10);
}

}  // namespace
}  // namespace nlrheo
