// The coupled anti-plane flows (scene/flow2d.hpp): the exact Jacobian, the reduction of a wide
// channel to the 1D incline, the discrete balance and mesh convergence, both models.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

FlowScene flow_from(const std::string& toml) {
  ParamReader p = ParamReader::from_string(toml, "<test>");
  FlowScene s = read_flow2d(p);
  p.finish();
  return s;
}

const char* kGradientLaw = R"(
[rheology]
law = "power"
mu_c = 0.267
b = 1.148
alpha = 1.0
nu = 8.08
)";
// The gradient law that matches the NGF glass beads below near yield (mu_c = mu_s, nu = A^2/mu_s,
// b the same slope): the issue's comparison in the split-bottom cell.
const char* kGradientGlassBeads = R"(
[rheology]
law = "power"
mu_c = 0.3819
b = 0.9377
alpha = 1.0
nu = 0.60330
)";
const char* kNgfLaw = R"(
[rheology]
model = "ngf"
A = 0.48
mu_s = 0.3819
b = 0.9377
)";

std::string channel(const std::string& law, double theta, double W, double h, int n_y, int n_z,
                    const std::string& extra = "") {
  return fmt::format(
      "[scene]\ngeometry = \"channel\"\n{}\n[channel]\ntheta = {}\nW = {}\nh = {}\n{}\n"
      "[grid]\nn_y = {}\nn_z = {}\n",
      law, theta, W, h, extra, n_y, n_z);
}

std::string split_bottom(const std::string& law, double R_s, double R, double H, int n_r, int n_z,
                         const std::string& extra = "") {
  return fmt::format(
      "[scene]\ngeometry = \"split_bottom\"\n{}\n[split_bottom]\nR_s = {}\nR = {}\nH = {}\n"
      "Omega = 0.01\n{}\n[grid]\nn_r = {}\nn_z = {}\n",
      law, R_s, R, H, extra, n_r, n_z);
}

}  // namespace
}  // namespace nlrheo

namespace nlrheo {
namespace {
// The exact Jacobian against central differences at a perturbed guess, every row and column.
void check_jacobian(const FlowScene& s) {
  std::vector<double> x = flow2d_initial_guess(s);
  for (std::size_t k = 0; k < x.size(); ++k)
    x[k] += 0.05 * std::sin(1.7 * k);  // away from the guess' symmetries
  const std::vector<double> J = flow2d_jacobian(s, x);
  const std::size_t n = x.size();
  double worst = 0;
  std::size_t wr = 0, wc = 0;
  for (std::size_t c = 0; c < n; ++c) {
    const double h = 1e-6 * std::max(1.0, std::fabs(x[c]));
    std::vector<double> xp = x, xm = x;
    xp[c] += h, xm[c] -= h;
    const auto Rp = flow2d_residual(s, xp), Rm = flow2d_residual(s, xm);
    for (std::size_t r = 0; r < n; ++r) {
      const double fd = (Rp[r] - Rm[r]) / (2 * h);
      const double err = std::fabs(fd - J[r * n + c]) / (1e-6 + std::fabs(fd));
      if (err > worst) worst = err, wr = r, wc = c;
    }
  }
  EXPECT_LT(worst, 1e-5) << "row " << wr << " (field " << wr % s.dof() << ") col " << wc << " (field "
                         << wc % s.dof() << "): J = " << J[wr * n + wc];
}

TEST(Flow2D, JacobianMatchesFiniteDifferences) {
  for (const char* law : {kGradientLaw, kNgfLaw}) {
    SCOPED_TRACE(law);
    check_jacobian(flow_from(channel(law, 24, 8, 4, 6, 4, "sidewalls = \"friction\"\nmu_w = 0.2\n")));
    check_jacobian(flow_from(channel(law, 24, 8, 4, 6, 4, "[boundary.base]\ntype = \"local\"\n")));
    check_jacobian(flow_from(split_bottom(law, 4, 6, 3, 6, 4, "R_i = 1\n")));
  }
}
}  // namespace
}  // namespace nlrheo

namespace nlrheo {
namespace {

// The largest relative discrete momentum imbalance a converged solve may leave: the scheme is
// conservative (every face stress enters its two cells with opposite signs), so the wall loads
// balance the driving to the solver's tolerance, not to the discretisation's order.
constexpr double kBalanceTolerance = 1e-9;

FlowSolution solve_converged(const FlowScene& s) {
  FlowSolution sol = solve_flow2d(s, false);
  EXPECT_TRUE(sol.converged) << sol.message;
  return sol;
}

// The 1D incline of the same law, angle, depth and base condition (free surface), on a fine
// node grid: u(z) interpolated at the 2D cell centres.
std::vector<double> incline_1d(const std::string& law, bool ngf, double theta, double h,
                               const std::vector<double>& z, bool no_flow_base) {
  const std::string base =
      no_flow_base ? fmt::format("type = \"dirichlet\"\n{} = 0.0", ngf ? "g" : "I") : "type = \"neumann\"";
  const auto r = test2d::solve1d_from(fmt::format(
      "[scene]\ngeometry = \"incline\"\n{}\n[incline]\nh = {}\ntheta = {}\nphi = 0.6\n[boundary.bottom]\n"
      "{}\n[boundary.top]\ntype = \"neumann\"\n[grid]\nn = 4001\n[solver]\nscheme = \"compact4\"\n",
      law, h, theta, base));
  EXPECT_EQ(r.sol.status, FlowStatus::Flowing) << r.sol.message;
  const std::vector<double>& zn = r.sol.field.z;
  std::vector<double> u(z.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    const auto it = std::upper_bound(zn.begin(), zn.end(), z[k]);
    const std::size_t b = std::clamp<std::size_t>(it - zn.begin(), 1, zn.size() - 1), a = b - 1;
    const double w = (z[k] - zn[a]) / (zn[b] - zn[a]);
    u[k] = (1 - w) * r.sol.u[a] + w * r.sol.u[b];
  }
  return u;
}

// A channel 40 times wider than deep has the 1D incline's u(z) at its centre, for both models.
// Measured (docs/numerics.md#coupled-flows), the largest difference relative to the surface speed
// at 20 cells over h: NGF 0.35 % (neumann base) and 2.8 % (no-flow base, g = 0 as the 1D incline),
// 4.0 and 5.1 times less at 40 cells (second order since the top cell no longer takes the free
// surface for a zero of the shear rate: it was 1.0 % and 3.9 %, first order, the top cell's mu 29 %
// low). The gradient law: 1.5 % and 9.0 %, first order, set by the top cells (its |gamma_dot| ~
// sqrt(depth)); the top cell's mu is 6 % low at any resolution.
struct ReductionCase {
  const char* law;
  bool ngf;
  double theta;
  bool no_flow_base;
  double max_error_coarse;  ///< at 20 cells over h, relative to the surface speed
  double min_ratio;         ///< error at 20 cells over the error at 40 (4: second order)
  double max_top_mu_error;  ///< the top cell's |mu/tan(theta) - 1| at 40 cells (0: not checked)
};

void expect_incline_reduction(const ReductionCase& c) {
  const double h = 10;
  double error[2], top_mu_error[2];
  for (int level = 0; level < 2; ++level) {
    const int n_z = 20 << level;
    std::string walls = "sidewalls = \"friction\"\nmu_w = 1e-4\n";  // the sidewalls carry 1e-5 of the weight
    if (c.no_flow_base)
      walls += std::string("[boundary.base]\ntype = \"dirichlet\"\n") + (c.ngf ? "g" : "I") + " = 0\n";
    const FlowScene s = flow_from(channel(c.law, c.theta, 40 * h, h, 200, n_z, walls));
    const FlowSolution sol = solve_converged(s);
    const std::vector<double> u1 = incline_1d(c.law, c.ngf, c.theta, h, s.z, c.no_flow_base);
    error[level] = 0;
    for (int j = 0; j < s.n_z; ++j)
      error[level] = std::max(error[level], std::fabs(sol.v[s.index(s.n_x - 1, j)] - u1[j]) / u1.back());
    // The stress ratio is tan(theta) throughout the 1D incline, the top cell's too.
    top_mu_error[level] =
        std::fabs(sol.mu[s.index(s.n_x - 1, s.n_z - 1)] / std::tan(c.theta * M_PI / 180) - 1);
    EXPECT_LT(std::fabs(flow2d_balance(sol).balance_error), kBalanceTolerance);
  }
  EXPECT_LT(error[0], c.max_error_coarse);
  EXPECT_GT(error[0] / error[1], c.min_ratio) << "errors " << error[0] << ", " << error[1];
  if (c.max_top_mu_error > 0) {
    EXPECT_LT(top_mu_error[1], c.max_top_mu_error) << "top cell's mu off by " << top_mu_error[1];
  }
}

TEST(Flow2D, WideChannelCentreIsTheInclineProfile) {
  expect_incline_reduction({kGradientLaw, false, 20.0, false, 0.02, 1.87, 0});
  expect_incline_reduction({kNgfLaw, true, 24.0, false, 0.005, 3.3, 0.01});
}

TEST(Flow2D, WideChannelOnANoFlowBase) {
  expect_incline_reduction({kGradientLaw, false, 20.0, true, 0.12, 1.87, 0});
  expect_incline_reduction({kNgfLaw, true, 24.0, true, 0.035, 3.3, 0.01});
}

// The split-bottom cell under NGF: a shear zone at the surface inside the split radius (the band
// leans inward as it rises), torques that balance, and r_c, W that converge with the grid.
// Gravity off, uniform P, the inner cylinder alone turning and a stress-free bottom: the flow does
// not depend on z and is the 1D annulus' (an independent code: node-based finite differences on
// omega's shear rate) with the inner wall's speed Omega R_i and neumann walls, both models.
// Measured (docs/numerics.md#coupled-flows): max |omega_2D - omega_1D| / Omega = 1.05e-2, 2.7e-3,
// 6.7e-4, 1.7e-4 (gradient) and 2.1e-2, 5.8e-3, 1.5e-3, 3.7e-4 (NGF) at 40, 80, 160, 320 cells:
// second order.
TEST(Flow2D, GravityFreeInnerCylinderIsThe1DAnnulus) {
  const double R_i = 20, R = 40, Omega = 0.005;
  for (const bool ngf : {false, true}) {
    const std::string law = ngf ? kNgfLaw : kGradientGlassBeads;
    const auto ref = test2d::solve1d_from(fmt::format(
        "[scene]\ngeometry = \"annulus\"\n{}\n[annulus]\nR_i = {}\nR_o = {}\nP = 1.0\nU_i = {}\n"
        "[boundary.bottom]\ntype = \"neumann\"\n[boundary.top]\ntype = \"neumann\"\n[grid]\nn = 4001\n"
        "[solver]\nscheme = \"second_order\"\n",
        law, R_i, R, Omega * R_i));
    ASSERT_EQ(ref.sol.status, FlowStatus::Flowing) << ref.sol.message;
    const std::vector<double>& r1 = ref.sol.field.r;
    std::vector<double> errors;
    for (int n_r : {40, 80}) {
      const FlowScene s = flow_from(fmt::format(
          "[scene]\ngeometry = \"split_bottom\"\n{}\n[split_bottom]\ndrive = \"inner_cylinder\"\n"
          "gravity = false\nP = 1.0\nR_i = {}\nR = {}\nH = 4\nOmega = {}\n[grid]\nn_r = {}\nn_z = 4\n",
          law, R_i, R, Omega, n_r));
      const FlowSolution sol = solve_converged(s);
      double e = 0, spread = 0;
      for (int i = 0; i < s.n_x; ++i) {
        const auto it = std::upper_bound(r1.begin(), r1.end(), s.x[i]);
        const std::size_t b = it - r1.begin(), a = b - 1;
        const double w = (s.x[i] - r1[a]) / (r1[b] - r1[a]);
        const double omega_1d = (1 - w) * ref.sol.omega[a] + w * ref.sol.omega[b];
        for (int j = 0; j < s.n_z; ++j) {
          e = std::max(e, std::fabs(sol.v[s.index(i, j)] - omega_1d) / Omega);
          spread = std::max(spread, std::fabs(sol.v[s.index(i, j)] - sol.v[s.index(i, 0)]) / Omega);
        }
      }
      EXPECT_LT(spread, 1e-9) << "the flow depends on z, n_r = " << n_r;
      errors.push_back(e);
    }
    EXPECT_LT(errors[1], ngf ? 8e-3 : 4e-3) << (ngf ? "NGF" : "gradient");
    EXPECT_GT(std::log2(errors[0] / errors[1]), 1.7) << (ngf ? "NGF" : "gradient") << ": not second order";
  }
}

TEST(Flow2D, SplitBottomShearZoneConverges) {
  double r_c[3], W[3];
  for (int level = 0; level < 3; ++level) {
    const FlowScene s = flow_from(split_bottom(kNgfLaw, 20, 30, 8, 28 << level, 8 << level, "R_i = 2\n"));
    const FlowSolution sol = solve_converged(s);
    const ShearZone z = fit_shear_zone(sol);
    ASSERT_TRUE(z.fitted) << z.message;
    r_c[level] = z.r_c, W[level] = z.W;
    EXPECT_LT(z.r_c, 20.0);
    EXPECT_GT(z.r_c, 15.0);
    EXPECT_GT(z.W, 0.5);
    EXPECT_LT(std::fabs(flow2d_balance(sol).balance_error), kBalanceTolerance);
  }
  // Successive differences shrink (measured: docs/numerics.md#coupled-flows).
  EXPECT_LT(std::fabs(r_c[1] - r_c[2]), 0.05) << r_c[0] << " " << r_c[1] << " " << r_c[2];
  EXPECT_LT(std::fabs(W[1] - W[2]), std::fabs(W[0] - W[1])) << W[0] << " " << W[1] << " " << W[2];
}

// The Newton steps' linear solve (solver.linear, docs/numerics.md#coupled-flows): on NGF's levels
// of kIterativeCells cells and more, FGMRES on a field split with BoomerAMG per field finds the
// flow LU finds.
TEST(Flow2D, IterativeLinearSolveFindsTheLuFlow) {
  const std::string cell = split_bottom(kNgfLaw, 20, 30, 8, 128, 64, "R_i = 2\n");
  const FlowScene fine = flow_from(cell);
  ASSERT_GE(fine.cells(), kIterativeCells);
  const FlowSolution it = solve_converged(fine);
  const FlowScene fine_lu = flow_from(cell + "[solver]\nlinear = \"lu\"\n");  // outlives its solution
  const FlowSolution lu = solve_converged(fine_lu);
  ASSERT_TRUE(lu.converged && it.converged);
  EXPECT_EQ(it.levels.back().linear, "iterative");
  EXPECT_EQ(it.levels.front().linear, "lu");  // the coarse levels
  EXPECT_EQ(lu.levels.back().linear, "lu");
  const ShearZone a = fit_shear_zone(lu), b = fit_shear_zone(it);
  ASSERT_TRUE(a.fitted && b.fitted);
  EXPECT_NEAR(b.r_c, a.r_c, 1e-9 * a.r_c);
  EXPECT_NEAR(b.W, a.W, 1e-9 * a.W);
  EXPECT_NEAR(flow2d_balance(it).driven, flow2d_balance(lu).driven,
              1e-9 * std::fabs(flow2d_balance(lu).driven));
  EXPECT_LT(std::fabs(flow2d_balance(it).balance_error), kBalanceTolerance);
}

// The gradient law with NGF's glass-bead parameters mapped near yield: the same cell solves and
// balances, and its shear zone sits where NGF's does to within the zone's width.
TEST(Flow2D, SplitBottomGradientLawBesideNgf) {
  ShearZone zone[2];
  for (int k = 0; k < 2; ++k) {
    const FlowScene s =
        flow_from(split_bottom(k == 0 ? kNgfLaw : kGradientGlassBeads, 20, 30, 8, 56, 16, "R_i = 2\n"));
    const FlowSolution sol = solve_converged(s);
    zone[k] = fit_shear_zone(sol);
    ASSERT_TRUE(zone[k].fitted) << zone[k].message;
    EXPECT_LT(std::fabs(flow2d_balance(sol).balance_error), kBalanceTolerance);
  }
  EXPECT_LT(std::fabs(zone[0].r_c - zone[1].r_c), zone[0].W) << zone[0].r_c << " vs " << zone[1].r_c;
  std::printf("split bottom 56 x 16: NGF r_c %.4f W %.4f, gradient r_c %.4f W %.4f\n", zone[0].r_c, zone[0].W,
              zone[1].r_c, zone[1].W);
}

// No-slip channel under NGF: the sidewalls carry part of the weight, and the balance holds.
TEST(Flow2D, NoSlipChannelBalances) {
  const FlowScene s = flow_from(channel(kNgfLaw, 24, 20, 10, 40, 20));
  const FlowSolution sol = solve_converged(s);
  const FlowBalance b = flow2d_balance(sol);
  EXPECT_GT(b.sidewalls, 0.05 * b.driving);
  EXPECT_LT(std::fabs(b.balance_error), kBalanceTolerance);
}

// Hard cases stay stable (NGF; the gradient law's limits: docs/physics.md#coupled-flows): a deep
// fill (H/R_s = 0.7, where the band closes under the surface), a shear zone that reaches the
// cylinder, rotation rates from 1e-6 to 1, and a channel just above the angle below which the
// solve fails (measured: 22.2 degrees flows, 22.0 does not converge; the solver has no static
// answer yet). Each converges with its wall loads balanced.
// The solve of `toml` (converged, its wall loads balanced); what the test reads of it: the
// surface shear zone (split bottom) or the sum of u over the cells (channel).
struct HardCase {
  ShearZone zone;
  double u_sum = 0;
};
HardCase solve_balanced(const std::string& toml) {
  const FlowScene s = flow_from(toml);
  const FlowSolution sol = solve_converged(s);
  EXPECT_LT(std::fabs(flow2d_balance(sol).balance_error), kBalanceTolerance) << toml;
  HardCase c;
  if (s.polar) c.zone = fit_shear_zone(sol);
  for (double v : sol.v) c.u_sum += v;
  return c;
}

std::string split_bottom_at(double Omega, double R, double H, int n_r, int n_z) {
  return fmt::format(
      "[scene]\ngeometry = \"split_bottom\"\n{}\n[split_bottom]\nR_s = 20\nR = {}\nH = {}\nOmega = {}\n"
      "[grid]\nn_r = {}\nn_z = {}\n",
      kNgfLaw, R, H, Omega, n_r, n_z);
}

TEST(Flow2D, HardCasesStayStable) {
  // deep fill: the surface centre far inside R_s (Fenistein & van Hecke's law gives 0.41 R_s)
  const ShearZone deep = solve_balanced(split_bottom_at(0.01, 30, 14, 60, 28)).zone;
  EXPECT_GT((20 - deep.r_c) / 20, 0.3) << deep.r_c;
  solve_balanced(split_bottom_at(0.01, 23, 8, 46, 16));  // the band reaches the cylinder
  const ShearZone slow = solve_balanced(split_bottom_at(1e-6, 30, 8, 60, 16)).zone;
  const ShearZone fast = solve_balanced(split_bottom_at(1.0, 30, 8, 60, 16)).zone;
  // NGF's rate dependence (b): the inertial band is wider than the quasi-static one.
  EXPECT_GT(fast.W, 1.5 * slow.W) << slow.W << " " << fast.W;
  const std::string walls = "sidewalls = \"friction\"\nmu_w = 0.1";
  const double q_near = solve_balanced(channel(kNgfLaw, 22.2, 20, 10, 40, 20, walls)).u_sum;
  const double q_steep = solve_balanced(channel(kNgfLaw, 24, 20, 10, 40, 20, walls)).u_sum;
  EXPECT_GT(q_near, 0);
  EXPECT_LT(q_near, 0.5 * q_steep);
}
}  // namespace
}  // namespace nlrheo
