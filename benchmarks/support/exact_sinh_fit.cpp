// See exact_sinh_fit.hpp.
#include "exact_sinh_fit.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace nlrheo::bench {

double exact_sinh_ell(const std::vector<double>& z, const std::vector<double>& u, double H) {
  const double h = H / 2, tol = 1e-9 * (z[1] - z[0]);
  std::size_t ip = z.size(), im = z.size();
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (std::fabs(z[i] - h) < tol) ip = i;
    if (std::fabs(z[i] + h) < tol) im = i;
  }
  if (ip == z.size() || im == z.size()) throw std::runtime_error("exact_sinh_ell: +-H/2 must be nodes");
  const double u_c = 0.5 * (u[ip] + u[im]), u_e = 0.5 * (u[ip] - u[im]);
  std::vector<double> zeta, v;
  double U = std::fabs(u_e);
  for (std::size_t i = 0; i < z.size(); ++i)
    if (std::fabs(z[i]) <= h + tol) U = std::max(U, std::fabs(u[i] - u_c));
  for (std::size_t i = 0; i < z.size(); ++i)
    if (std::fabs(z[i]) <= h + tol)
      zeta.push_back(std::clamp(z[i] / h, -1.0, 1.0)), v.push_back((u[i] - u_c) / U);
  const double ve = u_e / U;
  auto parts = [&](double c, double& chi2, double& dchi2) {
    const double sc = std::sinh(c), cc = std::cosh(c) / sc;
    double xx = 0, xy = 0, yy = 0, dxx = 0, dxy = 0, dyy = 0;
    for (std::size_t j = 0; j < zeta.size(); ++j) {
      const double S = std::sinh(zeta[j] * c) / sc;
      const double dS = zeta[j] * std::cosh(zeta[j] * c) / sc - S * cc;
      const double x = zeta[j] - S, y = v[j] - ve * S, dx = -dS, dy = -ve * dS;
      xx += x * x, xy += x * y, yy += y * y;
      dxx += 2 * x * dx, dxy += x * dy + dx * y, dyy += 2 * y * dy;
    }
    chi2 = yy - xy * xy / xx;
    dchi2 = dyy - 2 * xy * dxy / xx + xy * xy * dxx / (xx * xx);
  };
  const int n_scan = 120;
  std::vector<double> cs(n_scan), chi(n_scan), dchi(n_scan);
  int k = 0;
  for (int i = 0; i < n_scan; ++i) {
    cs[i] = std::exp(std::log(1e-2) + (std::log(5e2) - std::log(1e-2)) * i / (n_scan - 1));
    parts(cs[i], chi[i], dchi[i]);
    if (chi[i] < chi[k]) k = i;
  }
  double lo = cs[std::max(k - 1, 0)], hi = cs[std::min(k + 1, n_scan - 1)], c2, d;
  parts(lo, c2, d);
  const bool lo_negative = d < 0;
  for (int it = 0; it < 200 && hi - lo > 4e-16 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    parts(mid, c2, d);
    ((d < 0) == lo_negative ? lo : hi) = mid;
  }
  return h / (0.5 * (lo + hi));
}

}  // namespace nlrheo::bench
