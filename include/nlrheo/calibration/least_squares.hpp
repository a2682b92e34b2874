#pragma once
/// One general non-linear least-squares mechanism for every fit of nlrheo.
///
/// A damped Gauss-Newton (Levenberg-Marquardt) iteration on Eigen dense matrices, written here
/// rather than taken from Eigen's unsupported module so that the convergence tests, the
/// "no further improvement possible at machine precision" stall, the messages and the
/// covariance/condition-number diagnostics are ours and tested. Problems are small
/// (a few parameters, at most a few thousand residuals).
///
/// Step: solve [J; sqrt(lambda) D] delta = [-r; 0] by column-pivoted QR (D^2 = running max of
/// diag(J^T J), Marquardt scaling), accept if chi2 decreases, update lambda by the gain ratio
/// (Nielsen's rule).
///
/// Convergence (any of):
///   - chi2 == 0 exactly (or <= chi2_floor);
///   - scaled gradient max_j |J_j . r| / (|J_j| |r|) <= gradient_tol;
///   - accepted step |delta| <= step_tol (|p| + step_tol);
///   - actual and predicted chi2 reductions both <= reduction_tol chi2;
///   - stall: no damped step lowers chi2 any more (chi2 differences are below its rounding)
///     and the undamped Gauss-Newton step delta is below stall_step_tol (|p| + stall_step_tol)
///     or |J delta| <= stall_projection_tol |r|. The latter means the residual is orthogonal to
///     the range of J to that precision: the remaining parameter shift is ~1e-6 sqrt(dof)
///     standard errors, i.e. the minimum is resolved far below the statistical uncertainty.
/// Otherwise (iteration cap, non-finite residuals at p0, a stall far from a minimum):
/// converged = false with a message; the last accepted point is still returned.
///
/// Covariance: (J^T J)^-1 at the solution (from the SVD of J), multiplied by chi2/dof when
/// scale_by_residual is true (unweighted residuals: the scatter estimates sigma); unscaled when
/// the residuals are already divided by their sigma. A numerically rank-deficient J
/// (s_min <= eps max(m, n) s_max) gives +inf covariance entries and condition number.
#include <cstddef>
#include <functional>
#include <string>

#include <Eigen/Dense>

namespace nlrheo::calibration {

struct LeastSquaresProblem {
  std::size_t n_params = 0, n_residuals = 0;
  /// r(p), already divided by sigma when weighted; r is pre-sized to n_residuals.
  std::function<void(const Eigen::VectorXd& p, Eigen::VectorXd& r)> residual;
  /// dr/dp (n_residuals x n_params, pre-sized); may be empty: central differences are used.
  std::function<void(const Eigen::VectorXd& p, Eigen::MatrixXd& J)> jacobian;
};

struct LeastSquaresOptions {
  int max_iterations = 200;
  double gradient_tol = 1e-14;
  double step_tol = 1e-15;
  double reduction_tol = 1e-15;        ///< relative chi2 reduction (actual and predicted)
  double stall_step_tol = 1e-10;       ///< Gauss-Newton step accepted as "at the minimum" on stall
  double stall_projection_tol = 1e-6;  ///< or |J delta_GN| / |r| below this on stall
  /// chi2 at or below this counts as an exact fit (0: only chi2 == 0). For relative residuals
  /// of noise-free data, where the fit ends at rounding and no step criterion is meaningful.
  double chi2_floor = 0;
  double initial_lambda = 1e-3;  ///< damping, relative to diag(J^T J)
  double max_lambda = 1e30;
  /// false: no covariance at the end (no SVD): covariance, errors and condition_number are NaN.
  /// For callers that need the minimum and chi2 alone (params, chi2, converged are unchanged).
  bool covariance = true;
};

struct LeastSquaresResult {
  Eigen::VectorXd params, errors;  ///< errors = sqrt(diag(covariance))
  Eigen::MatrixXd covariance;      ///< see header comment for the scaling
  double chi2 = 0;                 ///< r . r at params
  int dof = 0;                     ///< n_residuals - n_params
  int iterations = 0;
  bool converged = false;
  std::string message;
  double condition_number = 0;  ///< of J^T J at params (+inf if rank deficient)
  Eigen::MatrixXd jacobian;     ///< J at params (for callers that propagate further)
  Eigen::VectorXd residuals;    ///< r at params
};

/// Central-difference Jacobian (step ~ cbrt(eps) (|p_j| + 1)).
Eigen::MatrixXd numerical_jacobian(const LeastSquaresProblem& problem, const Eigen::VectorXd& p);

/// Throws InputError on an inconsistent problem (sizes, missing residual, p0 size, n_residuals
/// < n_params). Never throws for non-convergence: see converged/message.
LeastSquaresResult solve_least_squares(const LeastSquaresProblem& problem, Eigen::VectorXd p0,
                                       const LeastSquaresOptions& options = {},
                                       bool scale_by_residual = true);

}  // namespace nlrheo::calibration
