#include "nlrheo/solvers/tridiagonal.hpp"

#include <cmath>

namespace nlrheo {

bool solve_tridiagonal(const Tridiagonal& T, const double* b, double* x, double* c) {
  const std::size_t n = T.size();
  double d = T.diag[0];
  bool ok = d != 0;
  c[0] = T.upper[0] / d;
  x[0] = b[0] / d;
  // Forward elimination stops at the first bad pivot: past it nothing is meaningful.
  for (std::size_t i = 1; i < n && ok; ++i) {
    d = T.diag[i] - T.lower[i] * c[i - 1];
    ok = d != 0 && std::isfinite(d);
    c[i] = T.upper[i] / d;
    x[i] = (b[i] - T.lower[i] * x[i - 1]) / d;
  }
  for (std::size_t i = n - 1; ok && i-- > 0;) x[i] -= c[i] * x[i + 1];
  return ok;
}

bool solve_tridiagonal(const Tridiagonal& T, std::vector<double>& b) {
  std::vector<double> c(T.size());
  return solve_tridiagonal(T, b.data(), b.data(), c.data());
}

}  // namespace nlrheo
