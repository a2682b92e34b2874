// Sweeps through Y = 1 with continuation (issue 4): the -1/2 divergence on both sides in linear
// response, thresholds located as rows, continuation cheaper than cold starts.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/sweep.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

SceneBuilder builder(const std::string& base, const std::string& param) {
  return [base, param](double v) { return test::scene_from(base, {fmt::format("{}={:.17g}", param, v)}); };
}

// The base scene of the shear-cell sweeps: the paper's cell (H = 45, Delta = 5) under
// `rheology`, with the same condition `wall` (the keys of one [boundary.*] table) on both walls.
std::string cell_base(const char* rheology, double P_w, double Y_b, int n, const std::string& wall) {
  return fmt::format(
      "{}[cell]\nH=45\nDelta=5\nP_w={}\nY_b={}\n[grid]\nn={}\n[boundary.bottom]\n{}[boundary.top]\n{}",
      rheology, P_w, Y_b, n, wall, wall);
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v;
  for (int k = 0; k < n; ++k) v.push_back(a + (b - a) * k / (n - 1));
  return v;
}

// Slope of ln(ell_analytic) vs ln|Y - 1| over the same rows: what the fitted exponent must match
// (exactly -1/2 below yield; above, l_> = sqrt(Y nu/(alpha (Y - 1))) adds (Y - 1)/(2Y)).
double analytic_slope(const SweepResult& r) {
  double mx = 0, my = 0;
  int n = 0;
  for (const auto& row : r.rows) mx += std::log(std::fabs(row.Y - 1)), my += std::log(row.ell_analytic), ++n;
  mx /= n, my /= n;
  double sxx = 0, sxy = 0;
  for (const auto& row : r.rows) {
    const double x = std::log(std::fabs(row.Y - 1)) - mx, y = std::log(row.ell_analytic) - my;
    sxx += x * x, sxy += x * y;
  }
  return sxy / sxx;
}

// Linear response: every row flows, and the paper's sinh fit of its profile gives the analytic
// length. Fatal on a row that does not flow: call it in ASSERT_NO_FATAL_FAILURE.
void expect_fitted_lengths_analytic(const SweepResult& r) {
  for (const auto& row : r.rows) {
    ASSERT_EQ(row.status, "flowing") << row.message;
    EXPECT_NEAR(row.ell_fit / row.ell_analytic, 1.0, 2e-3) << "Y_b = " << row.value;
  }
}

// The indices of the rows where the state changes (status "transition"); no row may fail.
std::vector<std::size_t> transition_rows(const SweepResult& r) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    EXPECT_NE(r.rows[k].status, "failed") << r.rows[k].message;
    if (r.rows[k].status == "transition") out.push_back(k);
  }
  return out;
}

// Uniform pressure (P_w = P_b) and a tiny wall perturbation: linear response, so the paper's
// sinh fit of the solved profile must give the analytic length and the -1/2 divergence.
TEST(Sweep, SmallAmplitudeBelowYieldDivergesWithExponentMinusHalf) {
  const std::string base = cell_base(test::kFrictional, 1, 0.9, 1101, "type='dirichlet'\nI=1e-12\n");
  const SweepResult r = run_sweep("cell.Y_b", linspace(0.6, 0.96, 19), builder(base, "cell.Y_b"));
  ASSERT_EQ(r.rows.size(), 19u);
  ASSERT_NO_FATAL_FAILURE(expect_fitted_lengths_analytic(r));
  EXPECT_NEAR(r.exponent_below, -0.5, 0.01);
  EXPECT_NEAR(r.exponent_below, analytic_slope(r), 0.005);
}

TEST(Sweep, SmallAmplitudeAboveYieldFollowsTheAnalyticLength) {
  const std::string base = cell_base(test::kFrictionless, 1, 1.2, 1101, "type='local'\nfactor=1.0001\n");
  const SweepResult r = run_sweep("cell.Y_b", linspace(1.3, 2.5, 13), builder(base, "cell.Y_b"));
  ASSERT_NO_FATAL_FAILURE(expect_fitted_lengths_analytic(r));
  EXPECT_NEAR(r.exponent_above, analytic_slope(r), 0.01);
}

TEST(Sweep, NeumannThresholdIsLocatedAsARow) {
  const std::string base = cell_base(test::kFrictional, 0.6, 0.9, 901, "type='neumann'\n");
  const SweepResult r = run_sweep("cell.P_w", linspace(0.5, 0.9, 9), builder(base, "cell.P_w"));
  const std::vector<std::size_t> transitions = transition_rows(r);
  for (std::size_t k : transitions) {
    const auto& row = r.rows[k];
    EXPECT_NEAR(row.lambda_min, 0.0, 1e-9);
    ASSERT_GT(k, 0u);
    EXPECT_EQ(r.rows[k - 1].status, "flowing");
    EXPECT_EQ(r.rows[k + 1].status, "static");
    EXPECT_GT(row.value, r.rows[k - 1].value);
    EXPECT_LT(row.value, r.rows[k + 1].value);
  }
  EXPECT_EQ(transitions.size(), 1u);
}

TEST(Sweep, ContinuationNeedsFewerNewtonIterationsThanColdStarts) {
  const std::string base = fmt::format("{}[cell]\nP_w=0.4\nY_b=1\n[grid]\nn=1001\n", test::kFrictional);
  const auto values = linspace(0.8, 1.2, 41);
  const SweepResult r = run_sweep("cell.Y_b", values, builder(base, "cell.Y_b"));
  int warm = 0, cold = 0;
  for (std::size_t k = 1; k < r.rows.size(); ++k) {
    ASSERT_EQ(r.rows[k].status, "flowing");
    warm += r.rows[k].newton_iterations;
    cold += solve_scene(builder(base, "cell.Y_b")(values[k])).newton.iterations;
  }
  EXPECT_LT(warm, cold) << "warm " << warm << ", cold " << cold;
  std::printf("[ continuation ] Newton iterations over 40 steps: warm %d, cold %d\n", warm, cold);
}

TEST(Sweep, InclineThicknessSweepLocatesHStop) {
  // Sweeping h at fixed theta: the static -> flowing row sits at h_stop = (pi/2) sqrt(nu/(Y-1)).
  const double Y = 1.2, theta = std::atan(Y * 0.267) * 180 / M_PI;
  const double h_stop = M_PI / 2 * std::sqrt(8.08 / (Y - 1));
  const std::string base = fmt::format(
      "[scene]\ngeometry='incline'\n{}[incline]\nh=10\ntheta={:.17g}\n[grid]\nn=2001\n[solver]\nscheme='"
      "second_order'\n",
      test::kFrictional, theta);
  const SweepResult r = run_sweep("incline.h", linspace(5, 20, 7), builder(base, "incline.h"));
  const std::vector<std::size_t> transitions = transition_rows(r);
  for (std::size_t k : transitions) EXPECT_NEAR(r.rows[k].value / h_stop, 1.0, 1e-3);
  EXPECT_EQ(transitions.size(), 1u);
}

}  // namespace
}  // namespace nlrheo
