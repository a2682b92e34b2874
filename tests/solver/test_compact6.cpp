// compact6 (compact4 plus the deferred correction of Numerov's h^6 term, sixth-order velocity
// quadrature): agreement with compact4, accuracy, walls and geometries, warm starts, validation.
// The observed order is in test_convergence_order.cpp, the Jacobian in test_jacobian.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/solvers/discretization1d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

Solution1D solve_with(const std::string& toml, int n, const char* scheme) {
  const Solution1D sol =
      solve_scene(test::scene_from(fmt::format("{}[grid]\nn={}\n[solver]\nscheme='{}'\n", toml, n, scheme)));
  EXPECT_EQ(sol.status, FlowStatus::Flowing) << scheme << " n = " << n << ": " << sol.message;
  return sol;
}

// max_i |I_i / I_ref(z_i) - 1| over the nodes of `sol` (the reference grid refines it by `k`).
double nodal_error(const Solution1D& sol, const Solution1D& ref, std::size_t k) {
  double e = 0;
  for (std::size_t i = 0; i < sol.I.size(); ++i)
    if (ref.I[k * i] > 0) e = std::max(e, std::fabs(sol.I[i] / ref.I[k * i] - 1));
  return e;
}

std::string cell(const char* bottom = "type='local'\n", const char* top = "type='local'\n") {
  return fmt::format("{}[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n[boundary.bottom]\n{}[boundary.top]\n{}",
                     test::kFrictional, bottom, top);
}

// On the paper's cell compact6 is far more accurate than compact4 on the same grid, and both
// converge to the same solution (reference: compact4 on a 16x finer grid, error ~1e-13).
TEST(Compact6, AgreesWithCompact4AndIsMoreAccurateOnTheCell) {
  const Solution1D ref = solve_with(cell(), 16 * 352 + 1, "compact4");
  for (int n : {177, 353}) {
    const Solution1D c4 = solve_with(cell(), n, "compact4");
    const Solution1D c6 = solve_with(cell(), n, "compact6");
    const std::size_t k = (ref.I.size() - 1) / (c4.I.size() - 1);
    const double e4 = nodal_error(c4, ref, k), e6 = nodal_error(c6, ref, k);
    const double u4 = std::fabs(c4.wall_velocity / ref.wall_velocity - 1);
    const double u6 = std::fabs(c6.wall_velocity / ref.wall_velocity - 1);
    // Measured at n = 177 and 353: I 6.7e-7 and 4.2e-8 (compact4) against 3.2e-8 and 4.5e-10.
    EXPECT_LT(e6, e4 / 20) << "n = " << n << ": compact4 " << e4 << ", compact6 " << e6;
    EXPECT_LT(u6, u4 / 20) << "n = " << n << ": compact4 " << u4 << ", compact6 " << u6;
    EXPECT_EQ(c6.corrections > 0, true);
    EXPECT_EQ(c4.corrections, 0);
  }
}

// Walls: Dirichlet and local (one-sided correction rows), a no-flow wall (I = 0 there) and
// Neumann walls (mirrored rows), in the geometries that have them. compact6 always converges and
// is never less accurate in I than compact4 on the same grid (within 5 %); with Dirichlet-type
// walls only it is at least 10x more accurate. (At a Neumann wall both schemes share the mirrored
// wall row, whose error then dominates.)
TEST(Compact6, WallsAndGeometries) {
  const char* fr = test::kFrictional;
  struct Case {
    const char* name;
    std::string toml;
    bool dirichlet_walls;
  };
  const Case cases[] = {
      {"cell, local walls", cell(), true},
      {"cell, no-flow bottom", cell("type='dirichlet'\nI=0\n"), true},
      {"cell, neumann walls", cell("type='neumann'\n", "type='neumann'\n"), false},
      {"slab, dirichlet + neumann",
       fmt::format(
           "[scene]\ngeometry='slab'\n{}[slab]\nL=30\nY=1.2\n[boundary.bottom]\ntype='dirichlet'\nI=0.3\n"
           "[boundary.top]\ntype='neumann'\n",
           fr),
       false},
      {"incline", fmt::format("[scene]\ngeometry='incline'\n{}[incline]\nh=20\ntheta=25\nphi=0.6\n", fr),
       false},
      {"chute", fmt::format("[scene]\ngeometry='chute'\n{}[chute]\nW=40\nY_w=1.5\n", fr), false},
      {"planar gravity",
       fmt::format("[scene]\ngeometry='planar_gravity'\n{}[planar_gravity]\nL=40\nphi_g=0.05\nY_top=1.5\n",
                   fr),
       false},
  };
  for (const Case& c : cases) {
    constexpr int n = 401;  // (at 201 the no-flow wall's first node still dominates compact6's error: 2e-7)
    const Solution1D ref = solve_with(c.toml, 8 * (n - 1) + 1, "compact6");
    const Solution1D c4 = solve_with(c.toml, n, "compact4");
    const Solution1D c6 = solve_with(c.toml, n, "compact6");
    const double e4 = nodal_error(c4, ref, 8), e6 = nodal_error(c6, ref, 8);
    EXPECT_LE(e6, 1.05 * e4) << c.name << ": compact4 " << e4 << ", compact6 " << e6;
    if (c.dirichlet_walls) {
      EXPECT_LT(e6, e4 / 10) << c.name << ": compact4 " << e4 << ", compact6 " << e6;
    }
  }
}

// A warm start from compact6's own solution: one correction step (always taken), then Newton
// confirms at iteration 0; the solution does not move beyond round-off.
TEST(Compact6, WarmStartFromItsSolutionStays) {
  Solver1D solver(test::scene_from(fmt::format("{}[grid]\nn=353\n[solver]\nscheme='compact6'\n", cell())));
  const Solution1D a = solver.solve();
  ASSERT_EQ(a.status, FlowStatus::Flowing) << a.message;
  const Solution1D b = solver.solve(a.s);
  ASSERT_EQ(b.status, FlowStatus::Flowing) << b.message;
  EXPECT_EQ(b.newton.iterations, 1) << b.message;
  double d = 0;
  for (std::size_t i = 0; i < a.s.size(); ++i) d = std::max(d, std::fabs(a.s[i] - b.s[i]));
  EXPECT_LT(d, 1e-13);
  EXPECT_NEAR(b.wall_velocity / a.wall_velocity, 1.0, 1e-14);
}

// The correction computed with the residual's cached exponentials (the solver's path) equals the
// one computed from scratch (a fresh discretisation), to round-off.
TEST(Compact6, CorrectionDoesNotDependOnTheCache) {
  const Scene scene = test::scene_from(fmt::format("{}[grid]\nn=61\n[solver]\nscheme='compact6'\n", cell()));
  const StressField1D f = build_stress_field(scene);
  auto make = [&]() {
    return make_discretization(scene.rheology, f, scene.solver.scheme,
                               discrete_boundary(scene.rheology, scene.bottom, f.Y.front()),
                               discrete_boundary(scene.rheology, scene.top, f.Y.back()));
  };
  const Solution1D sol = Solver1D(scene).solve();
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  auto cached = make(), fresh = make();
  const std::size_t n = f.z.size();
  std::vector<double> R(n), t_cached(n), t_fresh(n);
  cached->residual(sol.s, R);
  cached->defect_correction(sol.s.data(), t_cached.data());
  fresh->defect_correction(sol.s.data(), t_fresh.data());
  double scale = 0;
  for (double v : t_fresh) scale = std::max(scale, std::fabs(v));
  ASSERT_GT(scale, 0);
  for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(t_cached[i], t_fresh[i], 1e-13 * scale) << "row " << i;
  EXPECT_EQ(t_fresh.front(), 0.0);  // Dirichlet rows carry no correction
  EXPECT_EQ(t_fresh.back(), 0.0);
}

// Velocity control converges with compact6 too (tau's stress derivative is included).
TEST(Compact6, VelocityControlRecoversTheStress) {
  const Solution1D a = solve_scene(test::scene_from(fmt::format(
      "{}[cell]\nP_w=0.6\nY_b=0.9\n[grid]\nn=705\n[solver]\nscheme='compact6'\n", test::kFrictional)));
  ASSERT_EQ(a.status, FlowStatus::Flowing) << a.message;
  const Solution1D b = solve_scene(test::scene_from(
      fmt::format("{}[cell]\nP_w=0.6\nU_w={:.17g}\n[grid]\nn=705\n[solver]\nscheme='compact6'\n",
                  test::kFrictional, a.wall_velocity)));
  ASSERT_EQ(b.status, FlowStatus::Flowing) << b.message;
  EXPECT_NEAR(b.tau / a.tau, 1.0, 1e-8) << b.message;
  EXPECT_LT(b.outer_iterations, 20);
}

TEST(Compact6, SceneValidation) {
  auto error_of = [](const std::string& toml) {
    try {
      test::scene_from(toml);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(
      test::scene_from(fmt::format("{}[grid]\nn=45\n[solver]\nscheme='compact6'\n", cell())).solver.scheme,
      Scheme::Compact6);
  EXPECT_NE(
      error_of(fmt::format("{}[grid]\nn=5\n[solver]\nscheme='compact6'\n", cell())).find("must be >= 7"),
      std::string::npos);
  EXPECT_NE(error_of(fmt::format(
                         "[scene]\ngeometry='annulus'\n{}[annulus]\nR_i=20\nR_o=50\nY_i=1.6\n[grid]\nn=101\n"
                         "[solver]\nscheme='compact6'\n",
                         test::kFrictional))
                .find("\"compact6\" is not available for the annulus"),
            std::string::npos);
  EXPECT_NE(error_of(fmt::format("{}[grid]\nn=7\n[solver]\nscheme='compact6'\n", cell()))
                .find("too coarse for \"compact6\""),
            std::string::npos);
  EXPECT_NE(error_of(fmt::format("{}[solver]\nscheme='compact8'\n", cell())).find("\"compact6\""),
            std::string::npos);
}

}  // namespace
}  // namespace nlrheo
