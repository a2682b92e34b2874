// Window slopes of a velocity profile and the local length; see include/nlrheo/calibration/rate_windows.hpp.
#include "nlrheo/calibration/rate_windows.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A rate enters l_loc only when it is resolved: farther than this many sigma from zero.
constexpr double kResolvedSigma = 2.0;

double dot(const std::vector<std::size_t>& bins, const std::vector<double>& c, const std::vector<double>& u) {
  double s = 0;
  for (std::size_t j = 0; j < bins.size(); ++j) s += c[j] * u[bins[j]];
  return s;
}
}  // namespace

double min_bin_spacing(const std::vector<double>& z) {
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < z.size(); ++k) spacing = std::min(spacing, std::fabs(z[k] - z[k - 1]));
  return spacing;
}

std::vector<double> RateWindows::slope_of(const std::vector<double>& u) const {
  std::vector<double> out(size());
  for (std::size_t w = 0; w < size(); ++w) out[w] = dot(bins[w], weights[w], u);
  return out;
}

RateWindows rate_windows(const ProfileData& p, double z_min, double z_max, int bins_per_window) {
  if (bins_per_window < 2)
    throw InputError(
        fmt::format("'{}': {} bins per shear-rate window: need at least 2", p.source, bins_per_window));
  std::vector<std::size_t> idx;
  for (std::size_t k = 0; k < p.z.size(); ++k)
    if (p.z[k] >= z_min && p.z[k] <= z_max) idx.push_back(k);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return p.z[a] < p.z[b]; });
  const auto m = static_cast<std::size_t>(bins_per_window);
  RateWindows w;
  // Window sizes: full windows from both ends inward, the remainder in the middle.
  const std::size_t full = idx.size() / m, rest = idx.size() % m;
  std::vector<std::size_t> sizes(full, m);
  if (rest >= 2 || (rest == 1 && full == 0))
    sizes.insert(sizes.begin() + static_cast<std::ptrdiff_t>(full / 2), rest);
  else if (rest == 1) sizes[full / 2] += 1;
  std::size_t start = 0;
  for (std::size_t n : sizes) {
    if (n >= 2)
      w.bins.emplace_back(idx.begin() + static_cast<std::ptrdiff_t>(start),
                          idx.begin() + static_cast<std::ptrdiff_t>(start + n));
    start += n;
  }
  if (w.bins.size() < 2)
    throw InputError(fmt::format("'{}': {} bins in [{}, {}] make fewer than 2 shear-rate windows of {} bins",
                                 p.source, idx.size(), z_min, z_max, bins_per_window));

  const bool blocks = p.u_blocks.size() >= 2, bin_errors = !p.u_err.empty();
  w.error_kind = blocks ? "blocks" : bin_errors ? "bins" : "none";
  double total = 0;
  for (const auto& b : w.bins) {
    double zbar = 0;
    for (std::size_t k : b) zbar += p.z[k];
    zbar /= static_cast<double>(b.size());
    double szz = 0;
    for (std::size_t k : b) szz += (p.z[k] - zbar) * (p.z[k] - zbar);
    std::vector<double> c;
    for (std::size_t k : b) c.push_back((p.z[k] - zbar) / szz);
    const double g = dot(b, c, p.u);
    double err = kNaN;
    if (blocks) {
      std::vector<double> gb;
      for (const auto& ub : p.u_blocks) gb.push_back(dot(b, c, ub));
      const double mean = std::accumulate(gb.begin(), gb.end(), 0.0) / static_cast<double>(gb.size());
      double var = 0;
      for (double x : gb) var += (x - mean) * (x - mean);
      var /= static_cast<double>(gb.size() - 1);
      err = std::sqrt(var / static_cast<double>(gb.size()));
    } else if (bin_errors) {
      double var = 0;
      for (std::size_t j = 0; j < b.size(); ++j) var += c[j] * c[j] * p.u_err[b[j]] * p.u_err[b[j]];
      err = std::sqrt(var);
    }
    double P = 0;
    if (!p.P.empty()) {
      for (std::size_t k : b) P += p.P[k];
      P /= static_cast<double>(b.size());
    } else {
      P = p.P_b;
    }
    const double scale = p.d / std::sqrt(P / p.rho);
    w.weights.push_back(std::move(c));
    w.z.push_back(zbar);
    w.gamma_dot.push_back(g), w.gamma_dot_err.push_back(err);
    w.I.push_back(std::fabs(g) * scale), w.I_err.push_back(err * scale);
    total += g * szz;  // the slopes weighted by their windows' spread: the overall trend's sign
  }
  w.orientation = total < 0 ? -1.0 : 1.0;
  return w;
}

LocalLengths local_lengths(const RateWindows& w) {
  LocalLengths out;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    const double g0 = w.orientation * w.gamma_dot[i], g1 = w.orientation * w.gamma_dot[i + 1];
    const double e0 = w.gamma_dot_err[i], e1 = w.gamma_dot_err[i + 1];
    const bool resolved =
        std::isnan(e0) ? (g0 > 0 && g1 > 0) : (g0 > kResolvedSigma * e0 && g1 > kResolvedSigma * e1);
    const double dz = w.z[i + 1] - w.z[i];
    out.z.push_back(0.5 * (w.z[i] + w.z[i + 1]));
    if (!resolved) {
      out.ell.push_back(kNaN), out.ell_err.push_back(kNaN);
      continue;
    }
    const double dln = std::log(g1 / g0);
    const double ell = dz / std::fabs(dln);
    // d ell / d ln g = ell^2 / dz; sigma(ln g) = sigma(g)/g.
    const double sln = std::hypot(e0 / g0, e1 / g1);
    out.ell.push_back(ell);
    out.ell_err.push_back(std::isnan(sln) ? kNaN : ell * ell / dz * sln);
  }
  return out;
}

}  // namespace nlrheo::calibration
