// The NGF model (nonlocal granular fluidity; docs/physics.md#ngf) against its closed forms: the
// far-field decay length xi on both sides of mu_s, the slab between two Dirichlet walls
// (cosh/sinh), the incline's threshold H_stop, the schemes' convergence orders, and velocity
// control recovering the stress it was given.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/ngf1d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/sweep.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// Glass beads (Henann & Kamrin, PNAS 110, 6730, 2013).
constexpr double kA = 0.48, kMuS = 0.3819, kB = 0.9377;
const std::string kNgf = fmt::format("[rheology]\nmodel='ngf'\nA={}\nmu_s={}\nb={}\n", kA, kMuS, kB);

double xi_of(double mu) { return kA / std::sqrt(std::fabs(mu - kMuS)); }
double g_loc_of(double mu, double P) { return mu > kMuS ? std::sqrt(P) * (mu - kMuS) / (kB * mu) : 0.0; }

// A uniform slab: [slab] L, Y = mu/mu_s, P = 1, with the given walls and scheme.
Scene slab(double L, double Y, const std::string& walls, int n, const std::string& scheme) {
  return test::scene_from(kNgf +
                          fmt::format("[scene]\ngeometry='slab'\n[slab]\nL={}\nY={}\nP=1\n{}[grid]\nn={}\n"
                                      "[solver]\nscheme='{}'\n",
                                      L, Y, walls, n, scheme));
}

TEST(Ngf, SceneMapsOntoTheGradientLawNearYield) {
  const Scene s = slab(10, 1.2, "", 11, "compact4");
  ASSERT_TRUE(s.rheology.is_ngf());
  EXPECT_DOUBLE_EQ(critical_friction(s.rheology.law), kMuS);
  EXPECT_DOUBLE_EQ(s.rheology.nu, kA * kA / kMuS);  // l = xi below yield
  for (double Y : {0.7, 0.95, 1.05, 1.4})
    EXPECT_NEAR(relaxation_length(s.rheology, Y), xi_of(Y * kMuS), 1e-14 * xi_of(Y * kMuS));
}

// Far from a wall, g - g_loc decays as exp(-z/xi), xi = A/sqrt(|mu - mu_s|), below yield (g_loc
// = 0) and above. The slab is 40 xi long with a Neumann top, so the exact profile is
// g_loc + (g_0 - g_loc) cosh((L - z)/xi)/cosh(L/xi) and the length measured between 2 xi and
// 8 xi from the wall is xi to ~e^{-64}.
class NgfDecay : public ::testing::TestWithParam<double> {};

TEST_P(NgfDecay, FarFieldLengthIsXi) {
  const double Y = GetParam(), mu = Y * kMuS, xi = xi_of(mu), L = 40 * xi;
  const double gl = g_loc_of(mu, 1.0), g0 = gl + 0.5;
  const int n = 2001;  // h = xi/50
  const Scene s = slab(
      L, Y, fmt::format("[boundary.bottom]\ntype='dirichlet'\ng={}\n[boundary.top]\ntype='neumann'\n", g0), n,
      "compact4");
  const Solution1D sol = solve_scene(s);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  ASSERT_EQ(sol.g.size(), static_cast<std::size_t>(n));
  const std::size_t i1 = 100, i2 = 400;  // z = 2 xi and 8 xi
  const double ell = (sol.field.z[i2] - sol.field.z[i1]) / std::log((sol.g[i1] - gl) / (sol.g[i2] - gl));
  EXPECT_NEAR(ell / xi, 1.0, 1e-4) << "Y = " << Y;
  EXPECT_NEAR(ell / relaxation_length(s.rheology, Y), 1.0, 1e-4);
  // gamma_dot = g mu and I = gamma_dot/sqrt(P).
  EXPECT_NEAR(sol.gamma_dot[i1], sol.g[i1] * mu, 1e-15 * sol.gamma_dot[i1]);
  EXPECT_NEAR(sol.I[i1], sol.g[i1] * mu, 1e-15 * sol.I[i1]);
}

INSTANTIATE_TEST_SUITE_P(BothSidesOfYield, NgfDecay, ::testing::Values(0.7, 0.95, 1.05, 1.4),
                         [](const auto& info) { return test::param_name(fmt::format("Y_{}", info.param)); });

// Between two Dirichlet walls: g = g_loc + (g_0 - g_loc) sinh((L - z)/xi)/sinh(L/xi)
//                                      + (g_L - g_loc) sinh(z/xi)/sinh(L/xi).
double slab_error(double Y, int n, const std::string& scheme) {
  const double L = 10, mu = Y * kMuS, xi = xi_of(mu), gl = g_loc_of(mu, 1.0);
  const double g0 = 0.4, gL = 0.05;
  const Scene s =
      slab(L, Y,
           fmt::format("[boundary.bottom]\ntype='dirichlet'\ng={}\n[boundary.top]\ntype='dirichlet'\n"
                       "g={}\n",
                       g0, gL),
           n, scheme);
  const Solution1D sol = solve_scene(s);
  EXPECT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  double err = 0;
  for (std::size_t i = 0; i < sol.g.size(); ++i) {
    const double z = sol.field.z[i];
    const double exact = gl + (g0 - gl) * std::sinh((L - z) / xi) / std::sinh(L / xi) +
                         (gL - gl) * std::sinh(z / xi) / std::sinh(L / xi);
    err = std::max(err, std::fabs(sol.g[i] - exact));
  }
  return err;
}

TEST(Ngf, SlabBetweenDirichletWallsIsTheSinhSolution) {
  for (double Y : {0.8, 1.3}) {
    EXPECT_LT(slab_error(Y, 2001, "compact4"), 1e-11) << "Y = " << Y;  // truncation 6e-13, round-off
    EXPECT_LT(slab_error(Y, 201, "compact6"), 1e-12) << "Y = " << Y;
    EXPECT_LT(slab_error(Y, 2001, "second_order"), 2e-6) << "Y = " << Y;
  }
}

struct OrderCase {
  const char* scheme;
  double order;
  double tolerance;  ///< on the finest pair; compact6 is within 0.4 of 6 (5.6-6.0 measured at 41 -> 81)
};

class NgfOrder : public ::testing::TestWithParam<OrderCase> {};

TEST_P(NgfOrder, ObservedOrderIsTheScheme) {
  const auto [scheme, order, tolerance] = GetParam();
  for (double Y : {0.8, 1.3}) {
    const double e1 = slab_error(Y, 21, scheme), e2 = slab_error(Y, 41, scheme),
                 e3 = slab_error(Y, 81, scheme);
    // The coarse pair is pre-asymptotic (h = xi/3): at least the order, less a margin.
    EXPECT_GT(std::log2(e1 / e2), order - 0.3) << scheme << " Y = " << Y << ": " << e1 << " " << e2;
    EXPECT_NEAR(std::log2(e2 / e3), order, tolerance) << scheme << " Y = " << Y << ": " << e2 << " " << e3;
  }
}

INSTANTIATE_TEST_SUITE_P(Schemes, NgfOrder,
                         ::testing::Values(OrderCase{"second_order", 2, 0.2}, OrderCase{"compact4", 4, 0.2},
                                           OrderCase{"compact6", 6, 0.45}),
                         [](const auto& info) { return std::string(info.param.scheme); });

// The annulus (polar Laplacian, second order): no closed form, so Richardson on three grids
// (fine enough: at n = 101 the kink of |mu - mu_s| at r = 12.2 still shows; ratios measured
// 2.09, 4.25, 4.55 for n = 101 ... 1601).
TEST(Ngf, AnnulusConvergesAtSecondOrder) {
  auto g_outer = [](int n) {
    const Scene s =
        test::scene_from(kNgf + fmt::format("[scene]\ngeometry='annulus'\n[annulus]\nR_i=10\nR_o=20\n"
                                            "P=1\nY_i=1.5\n[grid]\nn={}\n",
                                            n));
    const Solution1D sol = solve_scene(s);
    EXPECT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
    return sol.g.back();  // at R_o (Neumann), a node of every grid
  };
  const double a = g_outer(201), b = g_outer(401), c = g_outer(801);
  EXPECT_NEAR(std::log2((a - b) / (b - c)), 2.0, 0.25) << a << " " << b << " " << c;
}

// Incline, g = 0 at the base and dg/dz = 0 at the free surface: the lowest eigenvalue of
// -A^2 psi'' + (mu_s - tan(theta)) psi is A^2 (pi/2h)^2 - (tan(theta) - mu_s), zero at
// H_stop = pi A/(2 sqrt(tan(theta) - mu_s)) (docs/physics.md#ngf-incline-threshold).
TEST(Ngf, InclineThresholdIsTheClosedForm) {
  for (double ratio : {1.05, 1.2, 1.6}) {
    const double tan_theta = ratio * kMuS;
    const double theta = std::atan(tan_theta) * 180 / M_PI;
    const double H_stop = M_PI * kA / (2 * std::sqrt(tan_theta - kMuS));
    auto scene_at = [&](double h) {
      return test::scene_from(kNgf +
                              fmt::format("[scene]\ngeometry='incline'\n[incline]\nh={}\ntheta={:.17g}\n"
                                          "[grid]\nn=2001\n",
                                          h, theta));
    };
    double lo = 0.5 * H_stop, hi = 2 * H_stop;
    ASSERT_GT(flow_threshold_eigenvalue(scene_at(lo)), 0);
    ASSERT_LT(flow_threshold_eigenvalue(scene_at(hi)), 0);
    for (int it = 0; it < 60; ++it) {
      const double m = 0.5 * (lo + hi);
      (flow_threshold_eigenvalue(scene_at(m)) > 0 ? lo : hi) = m;
    }
    EXPECT_NEAR(0.5 * (lo + hi) / H_stop, 1.0, 1e-4) << "tan(theta)/mu_s = " << ratio;
    // Below: static (g = 0); above: a flowing layer, g > 0 inside, u growing to the surface.
    const Solution1D below = solve_scene(scene_at(0.99 * H_stop));
    EXPECT_EQ(below.status, FlowStatus::Static) << below.message;
    const Solution1D above = solve_scene(scene_at(1.01 * H_stop));
    ASSERT_EQ(above.status, FlowStatus::Flowing) << above.message;
    EXPECT_EQ(above.g.front(), 0.0);
    for (std::size_t i = 1; i < above.g.size(); ++i) {
      EXPECT_GT(above.g[i], 0) << i;
      EXPECT_GT(above.u[i], above.u[i - 1]) << i;
    }
  }
}

TEST(Ngf, VelocityControlRecoversTheStress) {
  for (const char* walls : {"", "[boundary.top]\ntype='neumann'\n"}) {
    const Scene stress = slab(30, 1.2, walls, 601, "compact4");
    const Solution1D a = solve_scene(stress);
    ASSERT_EQ(a.status, FlowStatus::Flowing) << a.message;
    Scene velocity = stress;
    velocity.U_target = a.wall_velocity;
    velocity.as<SlabParams>().Y = 1.05;  // the seed of the search
    const Solution1D b = solve_scene(velocity);
    ASSERT_EQ(b.status, FlowStatus::Flowing) << b.message;
    EXPECT_NEAR(b.Y_parameter, 1.2, 1e-10) << b.message;
    EXPECT_NEAR(b.wall_velocity / a.wall_velocity, 1.0, 1e-11);
    EXPECT_GT(b.outer_iterations, 1);
  }
}

TEST(Ngf, ShearCellExampleFlowsSymmetrically) {
  ParamReader p =
      ParamReader::from_file(std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/ngf_glass_beads.toml");
  const Scene s = read_scene(p);
  p.finish();
  const Solution1D sol = solve_scene(s);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  const std::size_t n = sol.g.size();
  // Walls: g = g_loc at the wall stress; the bulk (below yield) creeps with g > 0.
  EXPECT_NEAR(sol.g.front(), g_loc_of(sol.field.mu_a.front(), sol.field.P.front()), 1e-15);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_GT(sol.g[i], 0) << i;
    EXPECT_NEAR(sol.g[i], sol.g[n - 1 - i], 1e-12 * sol.g.front()) << i;  // Thomas' sweep is one-sided
  }
  EXPECT_NEAR(sol.u[(n - 1) / 2], 0.0, 1e-12 * sol.wall_velocity);
}

}  // namespace
}  // namespace nlrheo
