// The one tridiagonal solver of the 1D layer: a solve against a known answer, in place and
// out of place alike, and a zero pivot reported rather than turned into NaN/Inf.
#include <gtest/gtest.h>

#include <vector>

#include "nlrheo/solvers/tridiagonal.hpp"

namespace nlrheo {
namespace {

// The 1D Laplacian with a stronger diagonal (diagonally dominant, like the Jacobian's rows).
Tridiagonal laplacian_like(std::size_t n) {
  Tridiagonal T(n);
  for (std::size_t i = 0; i < n; ++i) T.lower[i] = -1, T.diag[i] = 3, T.upper[i] = -1;
  return T;
}

TEST(Tridiagonal, SolvesAKnownSystemInAndOutOfPlace) {
  const std::size_t n = 7;
  const Tridiagonal T = laplacian_like(n);
  std::vector<double> x_true(n), b(n);
  for (std::size_t i = 0; i < n; ++i) x_true[i] = 1.0 + 0.5 * static_cast<double>(i);
  for (std::size_t i = 0; i < n; ++i) {
    b[i] = T.diag[i] * x_true[i];
    if (i > 0) b[i] += T.lower[i] * x_true[i - 1];
    if (i + 1 < n) b[i] += T.upper[i] * x_true[i + 1];
  }
  std::vector<double> x(n), scratch(n);
  ASSERT_TRUE(solve_tridiagonal(T, b.data(), x.data(), scratch.data()));
  std::vector<double> in_place = b;
  ASSERT_TRUE(solve_tridiagonal(T, in_place));
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(x[i], x_true[i], 1e-14 * x_true[i]) << "row " << i;
    EXPECT_EQ(in_place[i], x[i]) << "row " << i << ": the same arithmetic either way";
  }
}

TEST(Tridiagonal, ZeroPivotIsReported) {
  Tridiagonal first = laplacian_like(5);
  first.diag[0] = 0;
  std::vector<double> b(5, 1.0);
  EXPECT_FALSE(solve_tridiagonal(first, b));

  // A pivot that vanishes during elimination: rows 0-1 are singular ([1 1; 1 1]).
  Tridiagonal later = laplacian_like(5);
  later.diag[0] = 1, later.upper[0] = 1, later.lower[1] = 1, later.diag[1] = 1;
  std::vector<double> c(5, 1.0);
  EXPECT_FALSE(solve_tridiagonal(later, c));
}

}  // namespace
}  // namespace nlrheo
