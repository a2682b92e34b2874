// Tests of the general Levenberg-Marquardt mechanism.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nlrheo/calibration/least_squares.hpp"
#include "nlrheo/core/error.hpp"

namespace nc = nlrheo::calibration;

namespace {

/// Straight line y = a + b x with sigma, residuals weighted.
nc::LeastSquaresProblem line_problem(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double sigma,
                                     bool with_jacobian) {
  nc::LeastSquaresProblem pr;
  pr.n_params = 2;
  pr.n_residuals = static_cast<std::size_t>(x.size());
  pr.residual = [=](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    r = ((p[0] + p[1] * x.array()) - y.array()).matrix() / sigma;
  };
  if (with_jacobian)
    pr.jacobian = [=](const Eigen::VectorXd&, Eigen::MatrixXd& J) {
      J.col(0).setConstant(1.0 / sigma);
      J.col(1) = x / sigma;
    };
  return pr;
}

// Rosenbrock's valley as least squares, r = (10 (p1 - p0^2), 1 - p0): minimum 0 at (1, 1).
nc::LeastSquaresProblem rosenbrock() {
  nc::LeastSquaresProblem pr;
  pr.n_params = 2;
  pr.n_residuals = 2;
  pr.residual = [](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    r[0] = 10 * (p[1] - p[0] * p[0]);
    r[1] = 1 - p[0];
  };
  return pr;
}

}  // namespace

TEST(LeastSquares, LinearModelGivesTheExactLinearRegressionAndCovariance) {
  const int n = 25;
  Eigen::VectorXd x(n), y(n);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (int k = 0; k < n; ++k) {
    x[k] = 0.2 * k;
    y[k] = 1.5 - 0.7 * x[k] + noise(rng);
  }
  Eigen::MatrixXd A(n, 2);
  A.col(0).setOnes();
  A.col(1) = x;
  const Eigen::Vector2d exact = (A.transpose() * A).ldlt().solve(A.transpose() * y);
  const Eigen::Matrix2d cov_w = 0.01 * (A.transpose() * A).inverse();
  for (bool jac : {true, false}) {
    const auto pr = line_problem(x, y, 0.1, jac);
    Eigen::VectorXd p0 = Eigen::VectorXd::Zero(2);
    // Weighted: covariance unscaled, equals sigma^2 (A^T A)^-1.
    const auto w = nc::solve_least_squares(pr, p0, {}, false);
    EXPECT_TRUE(w.converged) << w.message;
    EXPECT_NEAR(w.params[0], exact[0], 1e-10);
    EXPECT_NEAR(w.params[1], exact[1], 1e-10);
    EXPECT_LT((w.covariance - cov_w).cwiseAbs().maxCoeff(), 1e-8 * cov_w.cwiseAbs().maxCoeff());
    EXPECT_NEAR(w.errors[1], std::sqrt(cov_w(1, 1)), 1e-8 * std::sqrt(cov_w(1, 1)));
    EXPECT_EQ(w.dof, n - 2);
    // Scaled by chi2/dof.
    const auto s = nc::solve_least_squares(pr, p0, {}, true);
    EXPECT_NEAR(s.covariance(0, 1), cov_w(0, 1) * s.chi2 / (n - 2), 1e-8 * std::abs(cov_w(0, 1)));
    // Condition number of J^T J.
    const Eigen::Matrix2d JtJ = A.transpose() * A / 0.01;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(JtJ);
    EXPECT_NEAR(w.condition_number, es.eigenvalues()[1] / es.eigenvalues()[0], 1e-6 * w.condition_number);
  }
}

TEST(LeastSquares, RosenbrockFromAFarStart) {
  nc::LeastSquaresProblem pr = rosenbrock();
  pr.jacobian = [](const Eigen::VectorXd& p, Eigen::MatrixXd& J) { J << -20 * p[0], 10, -1, 0; };
  Eigen::VectorXd p0(2);
  p0 << -1.2, 1.0;
  const auto r = nc::solve_least_squares(pr, p0, {}, false);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_NEAR(r.params[0], 1.0, 1e-12);
  EXPECT_NEAR(r.params[1], 1.0, 1e-12);
  EXPECT_LT(r.chi2, 1e-25);
}

TEST(LeastSquares, NonConvergenceIsReportedNotHidden) {
  const nc::LeastSquaresProblem pr = rosenbrock();  // finite-difference Jacobian
  Eigen::VectorXd p0(2);
  p0 << -1.2, 1.0;
  nc::LeastSquaresOptions o;
  o.max_iterations = 2;
  const auto r = nc::solve_least_squares(pr, p0, o, false);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 2);
  EXPECT_NE(r.message.find("iteration limit"), std::string::npos) << r.message;
  // Non-finite residual at the start.
  nc::LeastSquaresProblem bad = pr;
  bad.residual = [](const Eigen::VectorXd& p, Eigen::VectorXd& r) { r.setConstant(std::log(p[0])); };
  Eigen::VectorXd q(2);
  q << -1.0, 0.0;
  const auto b = nc::solve_least_squares(bad, q);
  EXPECT_FALSE(b.converged);
  EXPECT_NE(b.message.find("non-finite"), std::string::npos);
}

TEST(LeastSquares, RankDeficientJacobianGivesInfiniteErrorsAndCondition) {
  // r depends on p0 + p1 only.
  nc::LeastSquaresProblem pr;
  pr.n_params = 2;
  pr.n_residuals = 3;
  pr.residual = [](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    for (int k = 0; k < 3; ++k) r[k] = (p[0] + p[1]) * (k + 1) - 2.0 * (k + 1) + 0.01 * (k - 1);
  };
  pr.jacobian = [](const Eigen::VectorXd&, Eigen::MatrixXd& J) {
    for (int k = 0; k < 3; ++k) J(k, 0) = J(k, 1) = k + 1;
  };
  const auto r = nc::solve_least_squares(pr, Eigen::VectorXd::Zero(2));
  EXPECT_NEAR(r.params[0] + r.params[1], 2.0 - 0.02 / 14.0, 1e-9);
  EXPECT_TRUE(std::isinf(r.condition_number));
  EXPECT_TRUE(std::isinf(r.errors[0]));
}

TEST(LeastSquares, NumericalJacobianMatchesAnalytic) {
  nc::LeastSquaresProblem pr;
  pr.n_params = 3;
  pr.n_residuals = 4;
  pr.residual = [](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    for (int k = 0; k < 4; ++k) r[k] = std::exp(p[0] * k) + std::sin(p[1]) * p[2] * k * k;
  };
  Eigen::VectorXd p(3);
  p << 0.3, -0.8, 2.0;
  const Eigen::MatrixXd Jn = nc::numerical_jacobian(pr, p);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(Jn(k, 0), k * std::exp(p[0] * k), 1e-8 * (1 + k * std::exp(p[0] * k)));
    EXPECT_NEAR(Jn(k, 1), std::cos(p[1]) * p[2] * k * k, 1e-8 * (1 + 2.0 * k * k));
    EXPECT_NEAR(Jn(k, 2), std::sin(p[1]) * k * k, 1e-8 * (1 + k * k));
  }
}

TEST(LeastSquares, BadProblemIsInputError) {
  nc::LeastSquaresProblem pr;
  pr.n_params = 2;
  pr.n_residuals = 1;
  pr.residual = [](const Eigen::VectorXd&, Eigen::VectorXd& r) { r.setZero(); };
  EXPECT_THROW(nc::solve_least_squares(pr, Eigen::VectorXd::Zero(2)), nlrheo::InputError);
  pr.n_residuals = 3;
  EXPECT_THROW(nc::solve_least_squares(pr, Eigen::VectorXd::Zero(3)), nlrheo::InputError);
  pr.residual = nullptr;
  EXPECT_THROW(nc::solve_least_squares(pr, Eigen::VectorXd::Zero(2)), nlrheo::InputError);
}

// covariance = false skips the final SVD and nothing else: the minimum, chi2, the iteration
// count and the message are those of the default run bit for bit; the covariance outputs are NaN.
TEST(LeastSquares, WithoutCovarianceTheMinimumIsUnchanged) {
  nc::LeastSquaresProblem pr;
  pr.n_params = 3;
  pr.n_residuals = 40;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.01);
  Eigen::VectorXd t(40), y(40);
  for (int k = 0; k < 40; ++k) t[k] = 0.1 * k, y[k] = 2.0 * std::exp(-0.7 * t[k]) + 0.3 + noise(rng);
  pr.residual = [=](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    r = (p[0] * (-p[1] * t.array()).exp() + p[2] - y.array()).matrix();
  };
  pr.jacobian = [=](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
    J.col(0) = (-p[1] * t.array()).exp().matrix();
    J.col(1) = (-p[0] * t.array() * (-p[1] * t.array()).exp()).matrix();
    J.col(2).setOnes();
  };
  Eigen::VectorXd p0(3);
  p0 << 1.0, 0.2, 0.0;
  nc::LeastSquaresOptions lean;
  lean.covariance = false;
  const auto full = nc::solve_least_squares(pr, p0, {}, true);
  const auto bare = nc::solve_least_squares(pr, p0, lean, true);
  ASSERT_TRUE(full.converged) << full.message;
  EXPECT_NEAR(full.params[1], 0.7, 0.05);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(bare.params[j], full.params[j]);
    EXPECT_TRUE(std::isfinite(full.errors[j]) && full.errors[j] > 0);
    EXPECT_TRUE(std::isnan(bare.errors[j]));
  }
  EXPECT_EQ(bare.chi2, full.chi2);
  EXPECT_EQ(bare.iterations, full.iterations);
  EXPECT_EQ(bare.converged, full.converged);
  EXPECT_EQ(bare.message, full.message);
  EXPECT_TRUE(bare.covariance.array().isNaN().all());
  EXPECT_TRUE(std::isnan(bare.condition_number));
  EXPECT_TRUE(std::isfinite(full.condition_number));
}
