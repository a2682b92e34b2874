#pragma once
// Synthetic profiles under the DEM campaigns' conditions, from any solved shear cell (gradient
// law or NGF): 0.5 d bins, the generator's P per bin, an arbitrary velocity offset, and seeded
// block noise of the committed runs' order (see kDrift). Used by the estimators' tests of nu
// (test_nu_estimators.cpp) and of NGF's A (test_ngf_estimators.cpp).
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <fmt/format.h>

#include "nlrheo/calibration/block_errors.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo::test {

inline constexpr double kBin = 0.5;  // the DEM's bin width
// Noise: 24 blocks, each bin's u with a block-common drift (sd 0.03, as the DEM's plug) and
// independent bin noise of sd 5e-5 + 0.3 |du/dz| per block (the DEM's noise grows with the
// local rate). Measured on 2 d windows at Y_b = 0.7: rate errors 5e-5 .. 5e-3, i.e. ~5-10 % of
// the rate at the bulk edge and ~30 % where it is slowest; above yield 3-10 %. The committed
// DEM runs: 1e-5 .. 8e-4, 6-30 % at the bulk edges below yield (nu_diagnosis), 1.5-9 % above
// (the paper campaign); their edge rates are lower than these strong-buffer profiles'.
inline constexpr int kBlocks = 24;
inline constexpr double kDrift = 0.03, kBinNoiseFloor = 5e-5, kBinNoiseRelative = 0.3;

inline Solution1D solve_text(const std::string& text) {
  ParamReader p = ParamReader::from_string(text, "<test>");
  Scene s = read_scene(p);
  p.finish();
  return solve_scene(s);
}

/// The solution binned as the DEM bins (centres at +-0.25, +-0.75, ... on a grid whose nodes
/// include them), u offset by -0.21, P per bin. H, Delta, P_w are the generator's.
inline calibration::ProfileData binned_profile(const Solution1D& sol, const std::string& source, double H,
                                               double Delta, double P_w) {
  if (sol.status != FlowStatus::Flowing)
    throw NumericalError("synthetic profile not flowing: " + sol.message);
  calibration::ProfileData d;
  d.source = source;
  d.format = "csv";
  const double h = sol.field.z[1] - sol.field.z[0];
  const auto step = static_cast<std::size_t>(std::lround(kBin / h));
  for (std::size_t i = step / 2; i < sol.field.z.size(); i += step) {
    d.z.push_back(sol.field.z[i]);
    d.u.push_back(sol.u[i] - 0.21);
    d.P.push_back(sol.field.P[i]);
  }
  d.tau = std::fabs(sol.tau), d.P_b = 1, d.P_w = P_w, d.H = H, d.Delta = Delta;
  return d;
}

/// The same with seeded block noise: u = mean of the blocks, u_err their common-mode free errors.
inline calibration::ProfileData noisy(calibration::ProfileData d, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::vector<double> sd(d.z.size());
  for (std::size_t k = 0; k < d.z.size(); ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, d.z.size() - 1);
    sd[k] = kBinNoiseFloor + kBinNoiseRelative * std::fabs((d.u[b] - d.u[a]) / (d.z[b] - d.z[a]));
  }
  d.u_blocks.assign(kBlocks, d.u);
  for (auto& b : d.u_blocks) {
    const double drift = kDrift * n01(rng);
    for (std::size_t k = 0; k < b.size(); ++k) b[k] += drift + sd[k] * n01(rng);
  }
  for (std::size_t k = 0; k < d.z.size(); ++k) {
    double m = 0;
    for (const auto& b : d.u_blocks) m += b[k];
    d.u[k] = m / kBlocks;
  }
  d.u_err = calibration::deviation_errors(d.u_blocks, d.z, d.H);  // as the readers do (finish_profile)
  d.u_err_kind = "block_deviation";
  d.source += fmt::format("_noise{}", seed);
  return d;
}

}  // namespace nlrheo::test
