#pragma once
/// The stopping-angle estimator (issue 30 item 2; docs/nu_estimators.md#stopping-angle): the
/// threshold law of each model fitted to an incline campaign's flowing/stopped brackets.
///
/// Each thickness h_k gives a bracket: the layer stopped at theta_lo,k and flowed at theta_hi,k
/// (either end may be missing: a one-sided bracket). The model's stopping angle on a rough
/// incline (docs/physics.md#incline-threshold, #ngf-incline-threshold) is
///   gradient law:  theta_stop(h) = atan(mu_c (1 + nu pi^2 / (4 h^2)))      parameters (mu_c, nu)
///   NGF:           theta_stop(h) = atan(mu_s + A^2 pi^2 / (4 h^2))         parameters (mu_s, A)
/// Each bracket is interval-censored data: the true stopping angle, scattered about the law by a
/// Gaussian of standard deviation sigma (degrees), lies in [theta_lo, theta_hi], so
///   L = prod_k [Phi((theta_hi,k - f_k)/sigma) - Phi((theta_lo,k - f_k)/sigma)],  f_k = theta_stop(h_k).
/// The pair maximising ln L is the estimate; its covariance the inverse of the Hessian of -ln L
/// there (errors, correlation), checked by the profile likelihood (the interval where
/// -ln L rises by 1/2 with the other parameter re-fitted). The goodness of fit is the deviance
/// against the saturated model (every f_k at its bracket's middle), D = 2 sum ln(L_sat,k / L_k),
/// read as a chi2 with n - 2 degrees of freedom.
#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace nlrheo::calibration {

/// One thickness: the largest angle that stopped and the smallest above it that flowed (degrees;
/// NaN: none on that side).
struct StoppingBracket {
  double h = 0;
  double theta_stopped = 0, theta_flowing = 0;
  std::string label;  ///< e.g. the nominal thickness, for messages and the JSON
};

enum class ThresholdModel { Gradient, Ngf };

/// The model's stopping angle [deg] at thickness h for parameters p (gradient: mu_c, nu; NGF:
/// mu_s, A); NaN where tan would leave (0, 90 deg).
double threshold_theta_stop(ThresholdModel m, const std::array<double, 2>& p, double h);

/// ln of one bracket's likelihood, Phi((theta_flowing - f)/sigma) - Phi((theta_stopped - f)/sigma),
/// for a law with stopping angle f = theta_model there (degrees); a missing end is infinite. The
/// joint calibration's incline term (estimators/joint_fit.hpp).
double bracket_log_likelihood(const StoppingBracket& b, double theta_model, double sigma_deg);
/// Its saturated value: f at the bracket's middle; 0 (L = 1) for a one-sided bracket.
double bracket_saturated_log_likelihood(const StoppingBracket& b, double sigma_deg);

struct ThresholdFitOptions {
  double sigma_deg = 0.5;  ///< the scatter of a layer's stopping angle about the law (degrees)
};

struct ThresholdFit {
  ThresholdModel model = ThresholdModel::Gradient;
  std::array<double, 2> value{}, error{};          ///< Hessian errors
  std::array<std::array<double, 2>, 2> profile{};  ///< profile-likelihood interval per parameter
  double correlation = 0;
  double log_likelihood = 0, deviance = 0;
  int dof = 0, inside = 0;          ///< brackets the fitted law passes through
  std::vector<double> theta_model;  ///< the fitted law at each bracket's h
  bool converged = false;
  std::string message;
};

/// Validates the brackets (InputError naming the bracket: h finite and > 0; angles in (0, 90);
/// at least one end each; theta_stopped < theta_flowing when both given; at least 2 brackets
/// with both ends) and fits. NumericalError when no finite likelihood is found; a maximum
/// without curvature (the brackets do not fix both parameters) is converged = false with NaN
/// errors and the message saying so.
ThresholdFit fit_threshold(const std::vector<StoppingBracket>& brackets, ThresholdModel model,
                           const ThresholdFitOptions& options = {});

/// The brackets of an incline study's "stopping"."brackets" (pipeline/predict_incline.hpp):
/// h = h_deposit (else h_nominal); brackets without a stopped and a flowing run are kept
/// one-sided, those with neither end dropped.
std::vector<StoppingBracket> brackets_from_stopping(const nlohmann::json& stopping_brackets);

/// threshold_fit.json (docs/outputs.md#threshold-fit): {gradient: {mu_c, nu, correlation, ...},
/// ngf: {mu_s, A, correlation, ...}, brackets, sigma_deg, method}.
nlohmann::json threshold_fit_json(const std::vector<StoppingBracket>& brackets,
                                  const ThresholdFitOptions& options = {});

}  // namespace nlrheo::calibration
