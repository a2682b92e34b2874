// The Sturm-count lowest eigenvalue against a dense symmetric eigen-solve of the same matrix.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "nlrheo/solvers/threshold.hpp"

namespace nlrheo {
namespace {

TEST(Threshold, LowestEigenvalueMatchesDenseSolve) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.2, 1.8);
  const int n = 60;
  const double nu = 8.0, h = 0.5;
  std::vector<double> Y(n);
  for (auto& y : Y) y = U(rng);
  // Symmetrised pencil W^{-1/2} S W^{-1/2}, W = diag(1/2, 1, ..., 1/2).
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  const double k = nu / (h * h);
  for (int i = 0; i < n; ++i) {
    const double w = (i == 0 || i == n - 1) ? 0.5 : 1.0;
    S(i, i) = w * (2 * k + 1 - Y[i]);
    if (i + 1 < n) S(i, i + 1) = S(i + 1, i) = -k;
  }
  Eigen::VectorXd w_inv_sqrt = Eigen::VectorXd::Ones(n);
  w_inv_sqrt(0) = w_inv_sqrt(n - 1) = std::sqrt(2.0);
  const Eigen::MatrixXd A = w_inv_sqrt.asDiagonal() * S * w_inv_sqrt.asDiagonal();
  const double dense = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A).eigenvalues()(0);
  ThresholdProblem p;
  p.Y = Y, p.nu = nu, p.h = h;
  EXPECT_NEAR(lowest_eigenvalue(p), dense, 1e-10);
  EXPECT_EQ(count_eigenvalues_below(p, dense + 1e-8), 1u);
  EXPECT_EQ(count_eigenvalues_below(p, dense - 1e-8), 0u);
}

}  // namespace
}  // namespace nlrheo
