#pragma once
/// Fits of the rheological constants (Bouzid et al., PRL 111, 238301, 2013):
///   - the local law mu(I) = mu_c + b I^alpha (eq. mupow) from points (I_k, mu_k = tau/P_b);
///   - the non-local constant nu from relaxation lengths l(Y_b) on both sides of Y_b = 1,
///     l_< = sqrt(nu/(1 - Y)) (eq. ellbelow), l_> = sqrt(Y nu/(alpha (Y - 1))) (eq. ellabove),
///     evaluated through nlrheo::relaxation_length.
///
/// Both use solve_least_squares with positive parameters fitted in log form (ln mu_c, ln b,
/// ln alpha; ln nu) and report values and errors in the natural parameters (delta method,
/// cov_natural = diag(value) cov_log diag(value)). Errors (empty sigma): unweighted, sigma
/// from the residual scatter (chi2/dof); else weights 1/sigma^2, errors from those, and chi2
/// is the weighted chi2 (compare with dof for goodness of fit).
///
/// Starts are automatic: mu fit, a scan of 80 values of ln alpha on [ln 0.05, ln 5] with
/// (mu_c, b) from the weighted linear fit at each (the model is linear in them at fixed alpha),
/// best positive pair kept; nu fit, the closed-form least-squares sqrt(nu) (l is linear in
/// sqrt(nu)).
///
/// Caveat: l_< and l_> are linear-response results. Lengths from sinh fits whose
/// bulk edge is outside the linear window (see linear_window_measure) or which are flagged
/// degenerate bias nu; fitting nu by solving the full non-linear model is the better route
/// (fit_nonlinear, include/nlrheo/estimators/nonlinear_fit.hpp), not done in this library.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "nlrheo/calibration/least_squares.hpp"

namespace nlrheo::calibration {

struct ParamEstimate {
  double value = 0, error = 0;
};

struct MuFit {
  ParamEstimate mu_c, b, alpha;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< (mu_c, b, alpha); alpha row/col 0 if fixed
  double chi2 = 0;
  int dof = 0;
  bool converged = false;
  std::string message;
  // --- additions ---
  double correlation_mu_c_b = 0, correlation_mu_c_alpha = 0, correlation_b_alpha = 0;
  double condition_number = 0;  ///< of J^T J in the log parameters
  int iterations = 0;
};

/// mu = mu_c + b I^alpha from points (I_k, mu_k, mu_err_k); alpha fixed when fixed_alpha has a
/// value (its error 0). mu_err empty: unweighted.
/// InputError: mismatched lengths; I not finite and > 0; mu not finite; mu_err not finite and
/// > 0; fewer points than free parameters (weighted) or than free parameters + 1 (unweighted:
/// the scatter needs dof >= 1); fixed_alpha not finite and > 0.
MuFit fit_mu_power_law(std::span<const double> I, std::span<const double> mu, std::span<const double> mu_err,
                       std::optional<double> fixed_alpha = {});

struct NuFit {
  ParamEstimate nu;
  double chi2 = 0;
  int dof = 0;
  std::size_t points_below = 0, points_above = 0;
  bool converged = false;
  std::string message;
};

/// nu from relaxation lengths l(Y_k) on both sides of 1: l_< = sqrt(nu/(1-Y)),
/// l_> = sqrt(Y nu/(alpha (Y-1))). ell_err empty: unweighted.
/// InputError: mismatched lengths; Y not finite and > 0, or Y == 1; ell not finite and > 0;
/// ell_err not finite and > 0; no point (weighted) or fewer than 2 (unweighted); alpha not
/// finite and > 0.
NuFit fit_nu(std::span<const double> Y, std::span<const double> ell, std::span<const double> ell_err,
             double alpha);

namespace detail {
/// Residuals (mu_c + b I^alpha - mu_k)/sigma_k in p = (ln mu_c, ln b, ln alpha), or
/// p = (ln mu_c, ln b) when fixed_alpha has a value.
LeastSquaresProblem mu_problem(std::vector<double> I, std::vector<double> mu, std::vector<double> sigma,
                               std::optional<double> fixed_alpha);
/// Residuals (sqrt(nu) g_k - l_k)/sigma_k in p = (ln nu), g_k = relaxation_length(Y_k) at nu = 1.
LeastSquaresProblem nu_problem(std::vector<double> Y, std::vector<double> ell, std::vector<double> sigma,
                               double alpha);
}  // namespace detail

}  // namespace nlrheo::calibration
