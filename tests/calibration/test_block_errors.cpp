// Errors from the averaging blocks (block_errors.hpp): the common-mode free deviation errors and
// the block bootstrap of the sinh fit. Profiles are the paper's fit form itself, so the fit
// model is exact and only the noise model is under test.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "nlrheo/calibration/block_errors.hpp"
#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo {
namespace {
using calibration::bootstrap_sinh_fit;
using calibration::deviation_errors;
using calibration::fit_sinh_profile;

constexpr double kH = 45, kEll = 5, kGd = 2e-3, kEdge = 0.1;

std::vector<double> grid() {
  std::vector<double> z;
  for (double x = -27.25; x < 27.5; x += 0.5) z.push_back(x);
  return z;
}

// Blocks = exact profile + a common-mode drift of s.d. `drift` per block + independent noise
// of s.d. `sigma` per block and bin (seeded: the same numbers on every run).
std::vector<std::vector<double>> make_blocks(const std::vector<double>& z, int nb, double drift, double sigma,
                                             unsigned seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<std::vector<double>> b(static_cast<std::size_t>(nb));
  for (auto& blk : b) {
    const double c = drift * n01(gen);
    for (double x : z)
      blk.push_back(calibration::sinh_profile(x, kGd, kEll, 0.0, kEdge, kH) + c + sigma * n01(gen));
  }
  return b;
}

std::vector<double> mean_of(const std::vector<std::vector<double>>& b) {
  std::vector<double> m(b.front().size(), 0.0);
  for (const auto& blk : b)
    for (std::size_t k = 0; k < m.size(); ++k) m[k] += blk[k] / static_cast<double>(b.size());
  return m;
}

TEST(DeviationErrors, ACommonModeShiftCancelsAndATiltDoesNot) {
  const auto z = grid();
  std::vector<std::vector<double>> shift(3), tilt(3);
  const double c[3] = {0.0, 1e-3, -1e-3};
  for (int b = 0; b < 3; ++b)
    for (double x : z) {
      shift[b].push_back(0.1 * x + c[b]);
      tilt[b].push_back(0.1 * x + c[b] * x);
    }
  for (double e : deviation_errors(shift, z, kH)) EXPECT_LT(e, 1e-12 * 3);  // round-off, floored
  const auto et = deviation_errors(tilt, z, kH);
  // Bulk bins are symmetric about 0, so m_b = 0 for the tilt: the error is 1e-3 |z| sqrt(2/6).
  for (std::size_t k = 0; k < z.size(); ++k)
    EXPECT_NEAR(et[k], 1e-3 * std::fabs(z[k]) * std::sqrt(2.0 / 6.0), 1e-15);
}

TEST(DeviationErrors, RejectsTooFewBlocksAndMismatchedBins) {
  const auto z = grid();
  EXPECT_THROW(deviation_errors({std::vector<double>(z.size(), 1.0)}, z, kH), InputError);
  EXPECT_THROW(deviation_errors({std::vector<double>(z.size(), 1.0), std::vector<double>(3, 1.0)}, z, kH),
               InputError);
}

TEST(BlockBootstrap, AgreesWithTheFitErrorForIndependentNoise) {
  // 40 blocks of independent noise: the fit's error (from the deviation errors) and the block
  // bootstrap's must agree within the bootstrap's own sampling spread (~10-20 %).
  const auto z = grid();
  const auto blocks = make_blocks(z, 40, 0.0, 2e-3, 7);
  const auto err = deviation_errors(blocks, z, kH);
  const auto fit = fit_sinh_profile(z, mean_of(blocks), err, kH);
  ASSERT_TRUE(fit.converged);
  const auto bs = bootstrap_sinh_fit(z, blocks, err, kH, 400);
  EXPECT_GE(bs.converged, 390);
  EXPECT_GT(bs.ell_err / fit.ell_err, 0.7);
  EXPECT_LT(bs.ell_err / fit.ell_err, 1.4);
  EXPECT_GT(bs.gamma_dot_inf_err / fit.gamma_dot_inf_err, 0.7);
  EXPECT_LT(bs.gamma_dot_inf_err / fit.gamma_dot_inf_err, 1.4);
  EXPECT_LT(bs.ell_p16, fit.ell);
  EXPECT_GT(bs.ell_p84, fit.ell);
  EXPECT_LT(bs.gamma_dot_inf_p16, fit.gamma_dot_inf);
  EXPECT_GT(bs.gamma_dot_inf_p84, fit.gamma_dot_inf);
  // For a normal spread the errors (half the 16-84 range) equal the standard deviations.
  EXPECT_NEAR(bs.ell_err / bs.ell_sd, 1.0, 0.2);
  EXPECT_NEAR(bs.gamma_dot_inf_err / bs.gamma_dot_inf_sd, 1.0, 0.2);
  EXPECT_LT(std::fabs(fit.ell - kEll), 3 * fit.ell_err);  // and the truth is inside the error
  // Reproducible: the same seed draws the same resamples.
  const auto again = bootstrap_sinh_fit(z, blocks, err, kH, 400);
  EXPECT_EQ(again.ell_err, bs.ell_err);
}

TEST(BlockBootstrap, AFewRunawayResamplesDoNotSetTheError) {
  // 40 blocks of independent noise; in two of them the relaxing (sinh) part of the profile is
  // reversed 19-fold, so that a resample drawing them twice in all has no relaxation left: its
  // fit runs to the degenerate, linear limit. The error, from the central 68 % of the
  // resamples, must stay below the standard deviation, which follows that tail.
  const auto z = grid();
  auto blocks = make_blocks(z, 40, 0.0, 2e-3, 11);
  for (std::size_t b : {3u, 17u})
    for (std::size_t k = 0; k < z.size(); ++k) {
      const double linear = kGd * z[k];
      blocks[b][k] = linear - 19.0 * (blocks[b][k] - linear);
    }
  const auto err = deviation_errors(blocks, z, kH);
  const auto bs = bootstrap_sinh_fit(z, blocks, err, kH, 400);
  ASSERT_GE(bs.converged, 100);
  std::printf("runaway resamples: ell err %.3g (16-84), sd %.3g; gd err %.3g, sd %.3g\n", bs.ell_err,
              bs.ell_sd, bs.gamma_dot_inf_err, bs.gamma_dot_inf_sd);
  EXPECT_LT(bs.ell_err, 0.7 * bs.ell_sd);
  EXPECT_LT(bs.gamma_dot_inf_err, 0.5 * bs.gamma_dot_inf_sd);
  EXPECT_NEAR(bs.ell_err, 0.5 * (bs.ell_p84 - bs.ell_p16), 1e-12);
}

TEST(BlockBootstrap, ACommonModeDriftInflatesNeitherTheDeviationErrorsNorTheLength) {
  // A drift 50x the bin noise (a creeping plug): errors from the block means are ~50x too large
  // for what the fit sees (chi2/dof ~ 1/2500); the deviation errors and the bootstrap are not.
  const auto z = grid();
  const auto quiet = make_blocks(z, 20, 0.0, 1e-3, 11);
  const auto drifting = make_blocks(z, 20, 5e-2, 1e-3, 11 + 1);
  const auto eq = deviation_errors(quiet, z, kH), ed = deviation_errors(drifting, z, kH);
  double mean_ratio = 0;
  for (std::size_t k = 0; k < z.size(); ++k) mean_ratio += ed[k] / eq[k] / static_cast<double>(z.size());
  EXPECT_NEAR(mean_ratio, 1.0, 0.25);
  const auto fq = fit_sinh_profile(z, mean_of(quiet), eq, kH);
  const auto fd = fit_sinh_profile(z, mean_of(drifting), ed, kH);
  ASSERT_TRUE(fq.converged && fd.converged);
  EXPECT_NEAR(fd.ell_err / fq.ell_err, 1.0, 0.35);
  const auto bd = bootstrap_sinh_fit(z, drifting, ed, kH);
  EXPECT_NEAR(bd.ell_err / fd.ell_err, 1.0, 0.5);
  // Errors of the block means see the drift: each bin's error is ~ drift/sqrt(20).
  std::vector<double> mean_err(z.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    double m = 0, q = 0;
    for (const auto& b : drifting) m += b[k] / 20;
    for (const auto& b : drifting) q += (b[k] - m) * (b[k] - m);
    mean_err[k] = std::sqrt(q / 19 / 20);
  }
  const auto fm = fit_sinh_profile(z, mean_of(drifting), mean_err, kH);
  EXPECT_LT(fm.chi2 / fm.dof_effective, 0.01);  // the symptom seen on the paper campaign's runs
  EXPECT_GT(fd.chi2 / fd.dof_effective, 0.5);
  EXPECT_LT(fd.chi2 / fd.dof_effective, 2.0);
}

}  // namespace
}  // namespace nlrheo
