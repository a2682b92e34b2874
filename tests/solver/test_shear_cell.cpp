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
  return fmt::format("{}[cell]\nH=45\nDelta=5\nY_b={}\nP_b=1\nP_w={}\n[grid]\nn={}\n[solver]\nscheme='{}'\n"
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
