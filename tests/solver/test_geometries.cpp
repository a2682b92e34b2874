// The GDR MiDi geometries and velocity control (issue 4): thresholds, limits, conservation.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// ---- velocity control -------------------------------------------------------------------
// Solving at the wall velocity of a stress-controlled run must return its stress (issue: 1e-8).
constexpr double kVelocityControlTolerance = 1e-8;

struct VcCase {
  const char* name;
  std::string stress_scene;
  std::string Y_key, U_key;
};

class VelocityControl : public ::testing::TestWithParam<VcCase> {};

TEST_P(VelocityControl, RecoversTheStressOfAStressControlledRun) {
  const VcCase c = GetParam();
  const Scene stress = test::scene_from(c.stress_scene);
  const Solution1D a = solve_scene(stress);
  ASSERT_EQ(a.status, FlowStatus::Flowing) << a.message;

  ParamReader p = ParamReader::from_string(c.stress_scene, "<test>");
  // Replace the Y key by the U key: rebuild the TOML without the Y line.
  std::string text = c.stress_scene;
  const std::string y_leaf = c.Y_key.substr(c.Y_key.find('.') + 1) + "=";
  const auto pos = text.find("\n" + y_leaf);
  ASSERT_NE(pos, std::string::npos);
  text.erase(pos + 1, text.find('\n', pos + 1) - pos);
  ParamReader q = ParamReader::from_string(text, "<test>");
  q.apply_override(fmt::format("{}={:.17g}", c.U_key, a.wall_velocity));
  Scene velocity = read_scene(q);
  q.finish();
  ASSERT_TRUE(velocity.U_target.has_value());
  const Solution1D b = Solver1D(velocity).solve();
  ASSERT_EQ(b.status, FlowStatus::Flowing) << b.message;
  EXPECT_NEAR(b.tau / a.tau, 1.0, kVelocityControlTolerance) << c.name << ": " << b.message;
  EXPECT_NEAR(b.wall_velocity / a.wall_velocity, 1.0,
              1e-7);  // the outer loop may stop at |ln U - ln U_w| <= 1e-7 on a stall
  EXPECT_LT(b.outer_iterations, 20) << "outer Newton on ln tau should converge fast";
}

INSTANTIATE_TEST_SUITE_P(
    Geometries, VelocityControl,
    ::testing::Values(
        VcCase{"cell below yield",
               fmt::format("{}[cell]\nP_w=0.6\nY_b=0.9\n[grid]\nn=1101\n", test::kFrictional), "cell.Y_b",
               "cell.U_w"},
        VcCase{"cell above yield",
               fmt::format("{}[cell]\nP_w=0.8\nY_b=1.3\n[grid]\nn=1101\n", test::kFrictionless), "cell.Y_b",
               "cell.U_w"},
        VcCase{"slab",
               fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nL=30\nY=1.2\n[grid]\nn=601\n[boundary.bottom]"
                           "\ntype='dirichlet'\nI=0.3\n[boundary.top]\ntype='neumann'\n",
                           test::kFrictional),
               "slab.Y", "slab.U_w"},
        VcCase{
            "annulus",
            fmt::format("[scene]\ngeometry='annulus'\n{}[annulus]\nR_i=20\nR_o=50\nY_i=1.6\n[grid]\nn=601\n",
                        test::kFrictional),
            "annulus.Y_i", "annulus.U_i"},
        VcCase{"planar gravity",
               fmt::format("[scene]\ngeometry='planar_gravity'\n{}[planar_gravity]\nL=40\nphi_g=0.05\nY_top="
                           "1.5\n[grid]\nn=801\n",
                           test::kFrictional),
               "planar_gravity.Y_top", "planar_gravity.U_w"}),
    [](const auto& info) { return test::param_name(info.param.name); });

// ---- incline --------------------------------------------------------------------------------
std::string incline(double h, double theta, int n = 2001) {
  return fmt::format(
      "[scene]\ngeometry='incline'\n{}[incline]\nh={:.17g}\ntheta={:.17g}\nphi=0.6\n[grid]\nn={}\n"
      "[solver]\nscheme='second_order'\n",
      test::kFrictional, h, theta, n);
}

TEST(Incline, FlowThresholdIsHStop) {
  // I = 0 at the base, dI/dz = 0 at the surface: flow starts at h_stop = (pi/2) sqrt(nu/(Y - 1)).
  const double Y = 1.2, theta = std::atan(Y * 0.267) * 180 / M_PI;
  const double h_stop = M_PI / 2 * std::sqrt(8.08 / (Y - 1));
  double lo = 0.5 * h_stop, hi = 2 * h_stop;
  EXPECT_EQ(solve_scene(test::scene_from(incline(lo, theta))).status, FlowStatus::Static);
  EXPECT_EQ(solve_scene(test::scene_from(incline(hi, theta))).status, FlowStatus::Flowing);
  for (int it = 0; it < 16; ++it) {  // bracket 1.5 h_stop / 2^16 = 2e-5 h_stop
    const double mid = 0.5 * (lo + hi);
    (solve_scene(test::scene_from(incline(mid, theta))).status == FlowStatus::Static ? lo : hi) = mid;
  }
  EXPECT_NEAR(0.5 * (lo + hi) / h_stop, 1.0, 1e-3);  // issue's bar
}

TEST(Incline, ThinStaticThickFlowingWithNoFlowBase) {
  const double Y = 1.2, theta = std::atan(Y * 0.267) * 180 / M_PI;
  const double h_stop = M_PI / 2 * std::sqrt(8.08 / (Y - 1));
  const Solution1D thin = solve_scene(test::scene_from(incline(0.9 * h_stop, theta)));
  EXPECT_EQ(thin.status, FlowStatus::Static);
  const Solution1D thick = solve_scene(test::scene_from(incline(1.5 * h_stop, theta)));
  ASSERT_EQ(thick.status, FlowStatus::Flowing) << thick.message;
  EXPECT_EQ(thick.I.front(), 0.0);  // the base does not flow
  EXPECT_EQ(thick.u.front(), 0.0);
  for (std::size_t i = 1; i < thick.I.size(); ++i) EXPECT_GT(thick.I[i], 0);
  EXPECT_GT(thick.wall_velocity, 0);  // the surface moves
}

TEST(Incline, ThickLayersRecoverBagnold) {
  // Local rheology on an incline: I = I_loc uniform, gamma_dot = I sqrt(P), so the surface
  // velocity is (2/3) I_loc sqrt(phi cos theta) h^{3/2}. The non-local deficit is confined to a
  // layer of order l near the base: relative difference ~ l/h.
  const double Y = 1.2, theta = std::atan(Y * 0.267) * 180 / M_PI;
  const double I_loc = (Y * 0.267 - 0.267) / 1.148;
  double previous = 1;
  for (double h : {50.0, 200.0, 800.0}) {
    const Solution1D sol = solve_scene(test::scene_from(incline(h, theta, 4001)));
    ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
    const double bagnold = 2.0 / 3 * I_loc * std::sqrt(0.6 * std::cos(theta * M_PI / 180)) * std::pow(h, 1.5);
    const double rel = std::fabs(sol.wall_velocity / bagnold - 1);
    EXPECT_LT(rel, previous) << "h = " << h;
    previous = rel;
  }
  EXPECT_LT(previous, 0.02);
}

// ---- annulus --------------------------------------------------------------------------------
TEST(Annulus, ManufacturedSolutionConvergesAtSecondOrder) {
  // Manufacture the stress field: with I_m = A e^{k r}, Laplacian(I_m)/I_m = k^2 + k/r, so
  // mu_a = mu(I_m) (1 - nu (k^2 + k/r)) makes I_m exact. Dirichlet I_m at both radii.
  const double A = 0.05, k = -0.03, nu = 8.08, R_i = 20, R_o = 50;
  const PowerLaw law{0.267, 1.148, 1.0};
  auto I_m = [&](double r) { return A * std::exp(k * r); };
  std::vector<double> errors;
  for (int n : {101, 201, 401}) {
    const Scene scene = test::scene_from(fmt::format(
        "[scene]\ngeometry='annulus'\n{}[annulus]\nR_i={}\nR_o={}\nY_i=1.5\n[grid]\nn={}\n"
        "[boundary.bottom]\ntype='dirichlet'\nI={:.17g}\n[boundary.top]\ntype='dirichlet'\nI={:.17g}\n",
        test::kFrictional, R_i, R_o, n, I_m(R_i), I_m(R_o)));
    StressField1D f = build_stress_field(scene);
    for (std::size_t i = 0; i < f.z.size(); ++i) {
      f.mu_a[i] = law.mu(I_m(f.r[i])) * (1 - nu * (k * k + k / f.r[i]));
      f.Y[i] = f.mu_a[i] / 0.267;
    }
    const Solution1D sol = Solver1D(scene, f).solve();
    ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
    double e = 0;
    for (std::size_t i = 0; i < f.z.size(); ++i) e = std::max(e, std::fabs(sol.I[i] / I_m(f.r[i]) - 1));
    errors.push_back(e);
  }
  EXPECT_NEAR(std::log2(errors[0] / errors[1]), 2.0, 0.1);
  EXPECT_NEAR(std::log2(errors[1] / errors[2]), 2.0, 0.1);
}

TEST(Annulus, SmallNuApproachesTheLocalRheology) {
  // tau ~ 1/r^2: Y = Y_i (R_i/r)^2. Where Y > 1 and far from the walls compared with l, the
  // non-local solution is the local one up to O(nu) corrections.
  for (double nu : {1e-2, 1e-3}) {
    const Scene scene = test::scene_from(
        fmt::format("[scene]\ngeometry='annulus'\n[rheology]\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu={}\n"
                    "[annulus]\nR_i=20\nR_o=40\nY_i=2.0\n[grid]\nn=2001\n",
                    nu));
    const Solution1D sol = solve_scene(scene);
    ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
    // r = 22 (Y = 1.65): compare with I_loc.
    const std::size_t i = 200;
    const double I_loc = (sol.field.mu_a[i] - 0.267) / 1.148;
    EXPECT_NEAR(sol.I[i] / I_loc, 1.0, 20 * nu) << "nu = " << nu;
  }
}

// ---- chute and planar gravity ---------------------------------------------------------------
TEST(Chute, SymmetricPlugFlowWithCreepingCore) {
  const Scene scene = test::scene_from(
      fmt::format("[scene]\ngeometry='chute'\n{}[chute]\nW=40\nY_w=1.5\n[grid]\nn=801\n", test::kFrictional));
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  const std::size_t n = sol.u.size();
  EXPECT_EQ(sol.u.front(), 0.0);
  EXPECT_NEAR(sol.u.back(), 0.0, 1e-12 * sol.u[n / 2]);  // both walls at rest
  for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(sol.u[i], sol.u[n - 1 - i], 1e-10 * sol.u[n / 2]);
  EXPECT_GT(sol.u[n / 2], 0);
  // The core (Y < 1 for |z| < W/3) creeps: I is positive but far below its wall value.
  EXPECT_GT(sol.I[n / 2], 0);
  EXPECT_LT(sol.I[n / 2], 0.05 * sol.I.front());
}

TEST(PlanarGravity, CreepsBelowTheYieldDepth) {
  // P = 1 + 0.05 (40 - z): Y = 1.5/P drops below 1 at z = 30; below, I decays but stays > 0.
  const Scene scene = test::scene_from(fmt::format(
      "[scene]\ngeometry='planar_gravity'\n{}[planar_gravity]\nL=40\nphi_g=0.05\nY_top=1.5\n[grid]\nn=801\n",
      test::kFrictional));
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  EXPECT_EQ(sol.u.front(), 0.0);
  EXPECT_GT(sol.I.front(), 0);
  EXPECT_LT(sol.I.front(), 1e-2 * sol.I.back());  // measured: 1.2e-3
  // Decay rate deep in the creep zone close to the local l_< = sqrt(nu/(1 - Y)) (WKB).
  const std::size_t i = 200;  // z = 10, Y = 0.6
  const double rate = (std::log(sol.I[i + 10]) - std::log(sol.I[i - 10])) / (20 * sol.field.h);
  EXPECT_NEAR(rate * std::sqrt(8.08 / (1 - sol.field.Y[i])), 1.0, 0.1);
}

}  // namespace
}  // namespace nlrheo
