// The two paths of Newton1D (serial, PETSc SNES) give the same answer: the serial path takes
// SNES's iterates (newtonls with bt, written out in solvers/newton1d_serial.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

struct BackendCase {
  const char* name;
  std::string toml;
};

std::vector<BackendCase> backend_cases() {
  const std::string cell = "[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n";
  return {
      {"cell_compact4_n45",
       fmt::format("{}{}[grid]\nn=45\n[solver]\nscheme='compact4'\n", test::kFrictional, cell)},
      {"cell_compact4_n1409",
       fmt::format("{}{}[grid]\nn=1409\n[solver]\nscheme='compact4'\n", test::kFrictional, cell)},
      {"cell_second_order_n353",
       fmt::format("{}{}[grid]\nn=353\n[solver]\nscheme='second_order'\n", test::kFrictional, cell)},
      {"cell_frictionless", fmt::format("{}[cell]\nP_w=0.8\nY_b=1.3\n[grid]\nn=1101\n", test::kFrictionless)},
      {"slab_dirichlet_neumann",
       fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nL=30\nY=1.2\n[grid]\nn=601\n[boundary.bottom]\n"
                   "type='dirichlet'\nI=0.3\n[boundary.top]\ntype='neumann'\n",
                   test::kFrictional)},
      {"annulus",
       fmt::format("[scene]\ngeometry='annulus'\n{}[annulus]\nR_i=20\nR_o=50\nY_i=1.6\n[grid]\nn=601\n",
                   test::kFrictional)},
      {"chute", fmt::format("[scene]\ngeometry='chute'\n{}[chute]\nW=40\nY_w=1.5\n[grid]\nn=801\n",
                            test::kFrictional)},
      {"deep_creep",
       "[scene]\ngeometry='slab'\n[rheology]\nmu_c=0.094\nb=0.518\nalpha=0.5\nnu=0.1\n[slab]\nL=100\nY=0.01\n"
       "[grid]\nn=20001\n[boundary.bottom]\ntype='dirichlet'\nI=0.1\n[boundary.top]\ntype='neumann'\n"},
  };
}

NewtonResult run(const Discretization1D& disc, const Scene& scene, NewtonBackend backend,
                 std::vector<double>& s) {
  NewtonOptions o{scene.solver.tolerance, scene.solver.max_iterations, false, backend};
  Newton1D newton(disc, o);
  return newton.solve(s);
}

void expect_same(const NewtonResult& a, const std::vector<double>& sa, const NewtonResult& b,
                 const std::vector<double>& sb, const std::string& what) {
  ASSERT_EQ(a.converged, b.converged) << what;
  EXPECT_EQ(a.iterations, b.iterations) << what;
  EXPECT_EQ(a.residual_evaluations, b.residual_evaluations) << what;
  EXPECT_EQ(a.reason, b.reason) << what;
  ASSERT_EQ(a.history.size(), b.history.size()) << what;
  for (std::size_t k = 0; k < a.history.size(); ++k)
    EXPECT_NEAR(a.history[k], b.history[k], 1e-12 * a.history[0] + 1e-300) << what << ": history " << k;
  ASSERT_EQ(sa.size(), sb.size());
  double worst = 0;
  for (std::size_t i = 0; i < sa.size(); ++i)
    worst = std::max(worst, std::fabs(sa[i] - sb[i]) / (1 + std::fabs(sb[i])));
  // The iterates are the same arithmetic (same residual, Jacobian and Thomas code): only the
  // norms' rounding differs, and they decide nothing here.
  EXPECT_LE(worst, 1e-15) << what;
}

class NewtonBackends : public ::testing::TestWithParam<BackendCase> {};

TEST_P(NewtonBackends, SerialAndPetscGiveTheSameAnswer) {
  const Scene scene = test::scene_from(GetParam().toml);
  const Solver1D solver(scene);
  const std::vector<double> guess = solver.initial_guess();
  std::vector<double> s_serial = guess, s_petsc = guess;
  const NewtonResult serial = run(solver.discretization(), scene, NewtonBackend::Serial, s_serial);
  const NewtonResult petsc = run(solver.discretization(), scene, NewtonBackend::Petsc, s_petsc);
  ASSERT_TRUE(petsc.converged) << petsc.reason;
  EXPECT_EQ(petsc.backend, "petsc");
  EXPECT_EQ(serial.backend, "serial");
  expect_same(serial, s_serial, petsc, s_petsc, GetParam().name);

  // Warm start from the solution: same again (iteration 0 or one step, both paths).
  std::vector<double> w_serial = s_petsc, w_petsc = s_petsc;
  const NewtonResult ws = run(solver.discretization(), scene, NewtonBackend::Serial, w_serial);
  const NewtonResult wp = run(solver.discretization(), scene, NewtonBackend::Petsc, w_petsc);
  expect_same(ws, w_serial, wp, w_petsc, std::string(GetParam().name) + " warm");
}

INSTANTIATE_TEST_SUITE_P(Scenes, NewtonBackends, ::testing::ValuesIn(backend_cases()),
                         [](const auto& info) { return std::string(info.param.name); });

// Guesses that backtrack, or on which SNES gives up: test_newton_backtracking.cpp.

// The automatic choice: serial on one rank unless PETSC_OPTIONS talks to PETSc.
TEST(NewtonBackendsChoice, AutomaticIsSerialOnOneRankWithoutPetscOptions) {
  const char* env = std::getenv("PETSC_OPTIONS");
  const Scene scene = test::scene_from(
      fmt::format("{}[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n[grid]\nn=45\n[solver]\nscheme='compact4'\n",
                  test::kFrictional));
  const Solution1D sol = Solver1D(scene).solve();
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  EXPECT_EQ(sol.newton.backend, (env && *env) ? "petsc" : "serial");
}

}  // namespace
}  // namespace nlrheo
