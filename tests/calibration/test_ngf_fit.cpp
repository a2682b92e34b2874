// NGF's amplitude A from sinh-fit lengths (calibration/ngf_fit.hpp): validated on synthetic NGF
// profiles made by our own NGF solver (the paper's shear cell, glass-bead parameters), where
// the bulk's fluidity is exactly g_loc + C cosh(z/xi) if P is uniform there; and the weighted
// mean and its errors against their closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/calibration/ngf_fit.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo {
namespace {

constexpr double kA = 0.48, kMuS = 0.3819, kB = 0.9377;

calibration::ProfileResult synthetic_profile(double Y_b) {
  ParamReader p = ParamReader::from_string(
      fmt::format("[rheology]\nmodel='ngf'\nA={}\nmu_s={}\nb={}\n[cell]\nH=45\nDelta=5\nY_b={}\nP_w={}\n"
                  "[grid]\nn=3601\n",
                  kA, kMuS, kB, Y_b, Y_b < 1 ? 0.5 : 0.9),
      "<ngf synthetic>");
  const Scene s = read_scene(p);
  p.finish();
  const Solution1D sol = solve_scene(s);
  EXPECT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  const BulkAnalysis b = analyse_bulk(s, sol);
  EXPECT_TRUE(b.has_fit && b.fit.converged) << b.fit.message;
  calibration::ProfileResult r;
  r.source = fmt::format("Y_b={}", Y_b);
  r.mu = Y_b * kMuS, r.mu_err = 0;
  r.fit = b.fit;
  r.ell_err = b.fit.ell_err;
  r.in_nu_fit = true;
  return r;
}

// Noise-free NGF profiles on both sides of yield. Below yield A is recovered to 2e-3. Above
// yield the lengths are short (xi = 1.2-1.6 d) and the sinh fit is dominated by the bulk edge,
// where the buffer's stress (Y = 1.55 at the wall) already shapes g: A came out 0.3 % (Y_b =
// 1.25) and 0.8 % (1.4) low with weak buffers (P_w = 0.9), 0.4 % and 1 % low with P_w = 0.5.
// That is the sinh route's own bias near the buffers, as for the gradient law's nu; 1e-2 above.
TEST(NgfFit, RecoversAFromSyntheticNgfProfiles) {
  std::vector<calibration::ProfileResult> runs;
  for (double Y_b : {0.6, 0.7, 0.8, 1.25, 1.4}) runs.push_back(synthetic_profile(Y_b));
  const auto fit = calibration::fit_ngf_amplitude(runs, kMuS);
  ASSERT_EQ(fit.A_k.size(), runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k)
    EXPECT_NEAR(fit.A_k[k] / kA, 1.0, fit.mu[k] < kMuS ? 2e-3 : 1e-2)
        << runs[k].source << ": ell = " << fit.ell[k];
  EXPECT_NEAR(fit.A / kA, 1.0, 5e-3);
  // The gradient law's estimator of nu on the same lengths would need l_> = sqrt(Y nu/(Y - 1)):
  // above yield NGF's xi lacks the sqrt(Y), which is what tells the models apart in l(Y_b).
  const double Y = 1.4, xi = kA / std::sqrt((Y - 1) * kMuS);
  EXPECT_NEAR(fit.ell.back() / xi, 1.0, 1e-2);
  EXPECT_GT(std::fabs(fit.ell.back() / (xi * std::sqrt(Y)) - 1), 0.1);  // not the gradient law's l_>
}

// Weighted mean sum(w A)/sum(w), internal error 1/sqrt(sum w), scatter error sqrt(chi2/(n-1))
// times it: two points with lengths giving A = 0.4 and 0.6, errors 0.01 and 0.02.
TEST(NgfFit, WeightedMeanAndErrorsAreTheClosedForms) {
  std::vector<calibration::ProfileResult> runs(3);
  const double mu[] = {0.3, 0.5, 0.2}, A[] = {0.4, 0.6, 1.0}, err[] = {0.01, 0.02, 0.01};
  for (int k = 0; k < 3; ++k) {
    const double dmu = std::fabs(mu[k] - kMuS);
    runs[k].mu = mu[k];
    runs[k].fit.ell = A[k] / std::sqrt(dmu);
    runs[k].ell_err = err[k] / std::sqrt(dmu);
    runs[k].in_nu_fit = k < 2;  // the third is not usable for lengths: left out
  }
  const auto fit = calibration::fit_ngf_amplitude(runs, kMuS);
  ASSERT_EQ(fit.A_k.size(), 2u);
  const double w1 = 1e4, w2 = 2.5e3, mean = (w1 * 0.4 + w2 * 0.6) / (w1 + w2);
  EXPECT_NEAR(fit.A, mean, 1e-14);
  EXPECT_NEAR(fit.A_err_internal, 1 / std::sqrt(w1 + w2), 1e-15);
  const double chi2 = w1 * (0.4 - mean) * (0.4 - mean) + w2 * (0.6 - mean) * (0.6 - mean);
  EXPECT_NEAR(fit.chi2, chi2, 1e-10);
  EXPECT_NEAR(fit.A_err, std::sqrt(chi2) / std::sqrt(w1 + w2), 1e-14);  // scatter dominates
  const auto j = calibration::ngf_calibration_json(fit, kMuS, 0.01, kB, 0.05);
  EXPECT_EQ(j["A"]["n_profiles"], 2);
  EXPECT_NE(calibration::ngf_rheology_toml(j, "test").find("model = \"ngf\""), std::string::npos);
}

}  // namespace
}  // namespace nlrheo
