// The paper's shear cell: solution properties that any correct solve must have.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

std::string cell_scene(const char* rheology, double Y_b, double P_w, int n, const char* scheme = "compact4",
                       const char* bc = "local") {
  return fmt::format(
      "{}[cell]\nH=45\nDelta=5\nY_b={}\nP_b=1\nP_w={}\n[grid]\nn={}\n[solver]\nscheme='{}'\n"
      "[boundary.bottom]\ntype='{}'\n[boundary.top]\ntype='{}'\n",
      rheology, Y_b, P_w, n, scheme, bc, bc);
}

TEST(ShearCell, FrictionalDefaultFlowsAndIsAntisymmetric) {
  const Scene scene = test::scene_from(cell_scene(test::kFrictional, 0.9, 0.6, 2201));
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  const std::size_t n = sol.u.size();
  for (std::size_t i = 0; i < n; ++i) {
    // u(-z) = -u(z) and I(-z) = I(z): the cell and the grid are symmetric.
    EXPECT_NEAR(sol.u[i], -sol.u[n - 1 - i], 1e-12 * sol.wall_velocity);
    EXPECT_NEAR(sol.I[i], sol.I[n - 1 - i], 1e-10 * sol.I[i]);
    // gamma_dot = I sqrt(P/rho)/d
    EXPECT_DOUBLE_EQ(sol.gamma_dot[i], sol.I[i] * std::sqrt(sol.field.P[i]));
  }
  EXPECT_GT(sol.wall_velocity, 0);
}

}  // namespace
}  // namespace nlrheo

namespace nlrheo {
namespace {

// The original I-form equation nu I'' = I (1 - mu_a/mu(I)), evaluated on the output with plain
// second-order differences (independent of the solver's log form and of its scheme): what is
// left must be the stencil's truncation error nu h^2 I''''/12, i.e. shrink 4x per halving of h.
double i_form_residual(const Scene& scene, const Solution1D& sol, double* scale) {
  const auto& I = sol.I;
  const double h = sol.field.h, nu = scene.rheology.nu;
  double r = 0, s = 0;
  for (std::size_t i = 1; i + 1 < I.size(); ++i) {
    const double source = I[i] * (1 - sol.field.mu_a[i] / mu_of(scene.rheology.law, I[i]));
    r = std::max(r, std::fabs(nu * (I[i + 1] - 2 * I[i] + I[i - 1]) / (h * h) - source));
    s = std::max(s, std::fabs(source));
  }
  *scale = s;
  return r;
}

TEST(ShearCell, OriginalEquationResidualIsAtTruncationLevel) {
  for (const char* rheology : {test::kFrictional, test::kFrictionless}) {
    double r[2], scale[2];
    for (int k = 0; k < 2; ++k) {
      const Scene scene = test::scene_from(cell_scene(rheology, 0.9, 0.6, k == 0 ? 1101 : 2201));
      const Solution1D sol = solve_scene(scene);
      ASSERT_EQ(sol.status, FlowStatus::Flowing);
      r[k] = i_form_residual(scene, sol, &scale[k]);
    }
    EXPECT_LT(r[1] / scale[1], 1e-4);    // small against the equation's own terms
    EXPECT_NEAR(r[0] / r[1], 4.0, 0.3);  // and second-order: it is truncation, not solver error
  }
}

TEST(ShearCell, DirichletWallsAlwaysFlowEvenFarBelowYield) {
  // Y = 0.1 everywhere (P_w = P_b): the bulk creeps with l_< = sqrt(nu/0.9) from both walls.
  const Scene scene = test::scene_from(
      fmt::format("{}[cell]\nH=45\nDelta=5\nY_b=0.1\nP_w=1\n[grid]\nn=1101\n"
                  "[boundary.bottom]\ntype='dirichlet'\nI=1e-3\n[boundary.top]\ntype='dirichlet'\nI=1e-3\n",
                  test::kFrictional));
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  const double I_mid = sol.I[550];
  EXPECT_GT(I_mid, 0);
  // Creep depth: 27.5 d from each wall at l_< = 3.0 d, so I drops by ~e^{-9} (cosh profile).
  const double ell = std::sqrt(8.08 / 0.9);
  EXPECT_NEAR(std::log(I_mid / 1e-3), std::log(1.0 / std::cosh(27.5 / ell)), 0.05);
}

TEST(ShearCell, NeumannWallsBelowThresholdAreStatic) {
  // Y < 1 everywhere: the lowest eigenvalue is >= min(1 - Y) > 0 -> static, I = 0.
  const Scene scene = test::scene_from(cell_scene(test::kFrictional, 0.5, 0.9, 501, "compact4", "neumann"));
  const Solution1D sol = solve_scene(scene);
  EXPECT_EQ(sol.status, FlowStatus::Static) << sol.message;
  EXPECT_GT(sol.lambda_min, 0);
  EXPECT_EQ(sol.wall_velocity, 0);
  for (double v : sol.I) EXPECT_EQ(v, 0.0);
}

TEST(ShearCell, NeumannThresholdSeparatesStaticFromFlowing) {
  // Buffers above yield, bulk below: whether the cell flows is decided by the sign of the lowest
  // eigenvalue. Scan the wall pressure through the threshold; on the flowing side the solve
  // must converge to I > 0 everywhere, on the static side report static.
  int flowing = 0, stat = 0;
  for (double P_w : {0.5, 0.6, 0.7, 0.8, 0.85, 0.9}) {
    const Scene scene = test::scene_from(cell_scene(test::kFrictional, 0.9, P_w, 901, "compact4", "neumann"));
    const Solution1D sol = solve_scene(scene);
    ASSERT_TRUE(std::isfinite(sol.lambda_min));
    if (sol.lambda_min < 0) {
      ASSERT_EQ(sol.status, FlowStatus::Flowing) << "P_w = " << P_w << ": " << sol.message;
      for (double v : sol.I) ASSERT_GT(v, 0);
      ++flowing;
    } else {
      EXPECT_EQ(sol.status, FlowStatus::Static) << "P_w = " << P_w;
      ++stat;
    }
  }
  EXPECT_GT(flowing, 0);  // the scan really crosses the threshold
  EXPECT_GT(stat, 0);
}

TEST(Slab, NeumannUniformStressThresholdIsYEqualsOne) {
  // Uniform Y with dI/dn = 0: the lowest mode is uniform, lambda_min = 1 - Y exactly, and the
  // flowing solution is the local one, I = I_loc(Y).
  for (double Y : {0.99, 1.01}) {
    const Scene scene =
        test::scene_from(fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nL=30\nY={}\n[grid]\nn=301\n"
                                     "[boundary.bottom]\ntype='neumann'\n[boundary.top]\ntype='neumann'\n",
                                     test::kFrictional, Y));
    const Solution1D sol = solve_scene(scene);
    EXPECT_NEAR(sol.lambda_min, 1 - Y, 1e-12);
    if (Y < 1) {
      EXPECT_EQ(sol.status, FlowStatus::Static);
    } else {
      ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
      const double I_loc = I_loc_of(scene.rheology.law, Y * 0.267);
      for (double v : sol.I) EXPECT_NEAR(v / I_loc, 1.0, 1e-10);
    }
  }
}

TEST(ShearCell, LocalRheologyNeedsNoPde) {
  const Scene scene = test::scene_from(
      "[rheology]\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=0\n[cell]\nY_b=0.9\nP_w=0.6\n[grid]\nn=201\n");
  const Solution1D sol = solve_scene(scene);
  EXPECT_EQ(sol.method, "local");
  EXPECT_EQ(sol.status, FlowStatus::Flowing);
  for (std::size_t i = 0; i < sol.I.size(); ++i)
    EXPECT_DOUBLE_EQ(sol.I[i], sol.field.Y[i] > 1 ? (sol.field.mu_a[i] - 0.267) / 1.148 : 0.0);
}

TEST(ShearCell, PseudoTimeFromAPoorGuessReachesTheSameSolution) {
  const Scene newton = test::scene_from(cell_scene(test::kFrictionless, 0.9, 0.6, 601));
  Scene forced = newton;
  forced.solver.pseudo_time = PseudoTimeMode::Always;
  const Solution1D a = solve_scene(newton);
  Solver1D solver(forced);
  // A deliberately poor guess: I = 1e-30 everywhere but the walls.
  std::vector<double> guess(601, std::log(1e-30));
  guess.front() = std::log(a.I.front());
  guess.back() = std::log(a.I.back());
  const Solution1D b = solver.solve(guess);
  ASSERT_EQ(b.status, FlowStatus::Flowing) << b.message;
  EXPECT_TRUE(b.used_pseudo_time);
  for (std::size_t i = 0; i < a.I.size(); ++i) EXPECT_NEAR(b.I[i] / a.I[i], 1.0, 1e-10);
}

}  // namespace
}  // namespace nlrheo
