#include "nlrheo/solvers/threshold.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nlrheo {

std::size_t count_eigenvalues_below(std::span<const double> Y, double nu, double h, double lambda) {
  // S: diagonal 2k + q_i (halved at the ends), off-diagonal -k, k = nu/h^2, q = 1 - Y.
  const std::size_t n = Y.size();
  const double k = nu / (h * h);
  std::size_t negatives = 0;
  double d_prev = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool end = (i == 0 || i + 1 == n);
    const double w = end ? 0.5 : 1.0;
    const double diag = w * (2 * k + (1 - Y[i]) - lambda);
    double d = (i == 0) ? diag : diag - k * k / d_prev;
    // An exact zero pivot: perturb by one ulp of the scale (standard Sturm-count practice).
    if (d == 0) d = -std::numeric_limits<double>::epsilon() * (2 * k + 1);
    if (d < 0) ++negatives;
    d_prev = d;
  }
  return negatives;
}

double lowest_eigenvalue_neumann(std::span<const double> Y, double nu, double h) {
  auto [lo_it, hi_it] = std::minmax_element(Y.begin(), Y.end());
  double lo = 1 - *hi_it, hi = 1 - *lo_it;  // Rayleigh quotient bounds
  if (nu == 0) return lo;
  lo -= 1e-12 * (1 + std::fabs(lo));
  hi += 1e-12 * (1 + std::fabs(hi));
  for (int it = 0; it < 200 && hi - lo > 4 * std::numeric_limits<double>::epsilon() * (std::fabs(lo) + std::fabs(hi)); ++it) {
    const double mid = 0.5 * (lo + hi);
    if (count_eigenvalues_below(Y, nu, h, mid) >= 1) hi = mid;
    else lo = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace nlrheo
