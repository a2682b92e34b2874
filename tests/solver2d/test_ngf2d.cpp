// The 2D NGF solve (solvers/ngf2d.hpp) against the 1D one for an x-independent field: the same
// 5-point rows reduce to the 1D second-order scheme, so the discrete solutions agree to round-off;
// and a field that varies in x converges at second order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

const char* kNgf = "[rheology]\nmodel='ngf'\nA=0.48\nmu_s=0.3819\nb=0.9377\n";

// Plane shear under gravity: uniform tau, P = P_top + phi_g (L - z), so mu = tau/P crosses mu_s
// (Y = 1.2 at the top, 0.6 at the bottom); g = g_loc at the top wall, dg/dz = 0 at the bottom.
TEST(Ngf2D, XIndependentFieldReproduces1D) {
  const int n = 201;
  const std::string toml1 = fmt::format(
      "{}[scene]\ngeometry='planar_gravity'\n[planar_gravity]\nL=20\nP_top=1\nphi_g=0.05\n"
      "Y_top=1.2\n[grid]\nn={}\n[solver]\nscheme='second_order'\n",
      kNgf, n);
  const Solution1D sol1 = test2d::solve1d_from(toml1).sol;
  ASSERT_EQ(sol1.status, FlowStatus::Flowing) << sol1.message;

  for (const char* sides : {"[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n",
                            "[boundary.left]\ntype='neumann'\n[boundary.right]\ntype='neumann'\n"}) {
    const Scene2D scene2 = test2d::scene_from(fmt::format(
        "{}[field2d]\nL_x=8\nL_z=20\ntau='1.2*mu_c'\nP='1 + 0.05*(L_z - z)'\n{}"
        "[boundary.bottom]\ntype='neumann'\n[boundary.top]\ntype='local'\n[grid]\nn_x=5\nn_z={}\n",
        kNgf, sides, n));
    const Solution2D sol2 = solve_scene2d(scene2, false);
    ASSERT_EQ(sol2.status, Status2D::Flowing) << sol2.message;
    EXPECT_EQ(sol2.method, "ngf_direct");
    const auto& f = scene2.field;
    for (int j = 0; j < f.n_z; ++j)
      for (int i = 0; i < f.n_x; ++i) {
        const double a = sol2.gamma_dot[f.index(i, j)], b = sol1.gamma_dot[static_cast<std::size_t>(j)];
        ASSERT_NEAR(a, b, 1e-11 * std::fabs(b)) << "node (" << i << ", " << j << ")";
      }
    // field.csv carries the fluidity itself: the 1D g, and gamma_dot = g mu at every node.
    const io::CsvTable t = field_table(sol2);
    const auto at = std::find(t.names.begin(), t.names.end(), "g");
    ASSERT_NE(at, t.names.end());
    const auto& g = t.columns[static_cast<std::size_t>(at - t.names.begin())];
    ASSERT_EQ(g.size(), f.size());
    for (int j = 0; j < f.n_z; ++j)
      for (int i = 0; i < f.n_x; ++i) {
        const std::size_t node = f.index(i, j);
        ASSERT_NEAR(g[node], sol1.g[static_cast<std::size_t>(j)],
                    1e-11 * std::fabs(sol1.g[static_cast<std::size_t>(j)]));
        ASSERT_NEAR(g[node] * f.mu_a[node], sol2.gamma_dot[node], 1e-15 * std::fabs(sol2.gamma_dot[node]));
      }
    EXPECT_NE(field_vtr(sol2).find("Name=\"g\""), std::string::npos);
  }
  // The gradient law's table has no g.
  const Scene2D gradient = test2d::scene_from(test2d::step_scene(9, 11));
  const io::CsvTable tg = field_table(solve_scene2d(gradient, false));
  EXPECT_EQ(std::find(tg.names.begin(), tg.names.end(), "g"), tg.names.end());
}

// A field modulated in x (no closed form), above yield everywhere (Y = 1.1 ... 1.8: no kink of
// |mu - mu_s| inside, which would make the coarse grids pre-asymptotic): the shear rate at a
// node shared by three nested grids converges at second order in h (Richardson).
TEST(Ngf2D, ModulatedFieldConvergesAtSecondOrder) {
  auto centre_rate = [](int n) {
    const Scene2D s = test2d::scene_from(
        fmt::format("{}[field2d]\nL_x=20\nL_z=20\nmu_a='mu_c*(1.6 + 0.2*cos(2*pi*x/L_x) - 0.3*z/L_z)'\n"
                    "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n[boundary.bottom]"
                    "\ntype='local'\n"
                    "[boundary.top]\ntype='neumann'\n[grid]\nn_x={}\nn_z={}\n",
                    kNgf, n - 1, n));
    const Solution2D sol = solve_scene2d(s, false);
    EXPECT_EQ(sol.status, Status2D::Flowing) << sol.message;
    // Node (x, z) = (L_x/4, L_z/2): i = (n - 1)/4 with periodic spacing L_x/(n - 1), j = (n - 1)/2.
    return sol.gamma_dot[s.field.index((n - 1) / 4, (n - 1) / 2)];
  };
  const double a = centre_rate(41), b = centre_rate(81), c = centre_rate(161);
  EXPECT_NEAR(std::log2((a - b) / (b - c)), 2.0, 0.15) << a << " " << b << " " << c;
}

}  // namespace
}  // namespace nlrheo
