#include "nlrheo/calibration/block_errors.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <fmt/format.h>

#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_shape(const std::vector<std::vector<double>>& blocks, std::size_t bins) {
  if (blocks.size() < 2) throw InputError(fmt::format("{} averaging blocks: need at least 2", blocks.size()));
  for (std::size_t b = 0; b < blocks.size(); ++b)
    if (blocks[b].size() != bins)
      throw InputError(
          fmt::format("averaging block {} has {} bins, the profile {}", b, blocks[b].size(), bins));
}

double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return kNaN;
  double m = 0, q = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) q += (x - m) * (x - m);
  return std::sqrt(q / static_cast<double>(v.size() - 1));
}
}  // namespace

std::vector<double> deviation_errors(const std::vector<std::vector<double>>& blocks,
                                     std::span<const double> z, double H) {
  check_shape(blocks, z.size());
  std::vector<double> m(blocks.size(), 0.0);
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    int n = 0;
    for (std::size_t k = 0; k < z.size(); ++k)
      if (std::fabs(z[k]) <= 0.5 * H && std::isfinite(blocks[b][k])) m[b] += blocks[b][k], ++n;
    if (n == 0)
      throw InputError(fmt::format("averaging block {} has no bulk bin (|z| <= H/2 = {})", b, 0.5 * H));
    m[b] /= n;
  }
  // Floor: a fluctuation that is exactly common mode leaves only round-off, which must not
  // become a weight of 1e30.
  double scale = 0;
  for (const auto& b : blocks)
    for (double v : b)
      if (std::isfinite(v)) scale = std::max(scale, std::fabs(v));
  const double floor = 1e-12 * scale;
  std::vector<double> err(z.size());
  std::vector<double> dev;
  for (std::size_t k = 0; k < z.size(); ++k) {
    dev.clear();
    for (std::size_t b = 0; b < blocks.size(); ++b)
      if (std::isfinite(blocks[b][k])) dev.push_back(blocks[b][k] - m[b]);
    err[k] =
        dev.size() < 2 ? kNaN : std::max(floor, stddev(dev) / std::sqrt(static_cast<double>(dev.size())));
  }
  return err;
}

BootstrapFit bootstrap_sinh_fit(std::span<const double> z, const std::vector<std::vector<double>>& blocks,
                                std::span<const double> u_err, double H, int resamples, std::uint64_t seed) {
  check_shape(blocks, z.size());
  BootstrapFit out;
  out.resamples = resamples;
  // A 64-bit generator with its output reduced by hand: std::uniform_int_distribution is not
  // specified bit for bit, and the draws must be the same on every platform.
  std::mt19937_64 gen(seed);
  const std::size_t nb = blocks.size();
  std::vector<double> u(z.size()), ells, gds;
  std::vector<int> count(z.size());
  for (int r = 0; r < resamples; ++r) {
    std::fill(u.begin(), u.end(), 0.0);
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t i = 0; i < nb; ++i) {
      const std::size_t b = static_cast<std::size_t>(gen() % nb);
      for (std::size_t k = 0; k < z.size(); ++k)
        if (std::isfinite(blocks[b][k])) u[k] += blocks[b][k], ++count[k];
    }
    bool ok = true;
    for (std::size_t k = 0; k < z.size(); ++k) {
      if (count[k] == 0) ok = false;
      else u[k] /= count[k];
    }
    if (!ok) continue;
    try {
      const SinhFit f = fit_sinh_profile(z, u, u_err, H);
      if (!f.converged || !std::isfinite(f.ell) || !std::isfinite(f.gamma_dot_inf)) continue;
      ells.push_back(f.ell), gds.push_back(f.gamma_dot_inf);
    } catch (const InputError&) {
      continue;
    }
  }
  out.converged = static_cast<int>(ells.size());
  if (ells.size() < 10) {
    out.ell_err = out.gamma_dot_inf_err = out.ell_p16 = out.ell_p84 = kNaN;
    out.gamma_dot_inf_p16 = out.gamma_dot_inf_p84 = out.ell_sd = out.gamma_dot_inf_sd = kNaN;
    return out;
  }
  // Errors from the central 68 % of the resamples (half the 16-84 percentile range, the standard
  // deviation for a normal spread): near the degenerate limit a few resamples run to lengths of
  // hundreds of d, with gamma_dot_inf following through their correlation, and the standard
  // deviation then measures those few (gamma_dot_inf errors 10^3 times the fit's were seen on
  // above-yield DEM profiles whose central 68 % agreed with the fit within 2.5x).
  std::sort(ells.begin(), ells.end());
  std::sort(gds.begin(), gds.end());
  auto pct = [](const std::vector<double>& v, double p) {
    return v[static_cast<std::size_t>(std::lround(p * static_cast<double>(v.size() - 1)))];
  };
  out.ell_p16 = pct(ells, 0.16), out.ell_p84 = pct(ells, 0.84);
  out.gamma_dot_inf_p16 = pct(gds, 0.16), out.gamma_dot_inf_p84 = pct(gds, 0.84);
  out.ell_err = 0.5 * (out.ell_p84 - out.ell_p16);
  out.gamma_dot_inf_err = 0.5 * (out.gamma_dot_inf_p84 - out.gamma_dot_inf_p16);
  out.ell_sd = stddev(ells), out.gamma_dot_inf_sd = stddev(gds);
  return out;
}

}  // namespace nlrheo::calibration
