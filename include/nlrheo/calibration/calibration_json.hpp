#pragma once
/// The calibration.json of steps 1-3 (calibrate_steps.hpp; step 4 adds to it:
/// include/nlrheo/estimators/calibration_run.hpp) and the rheology.toml made from it.
#include <string>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibrate_steps.hpp"

namespace nlrheo::calibration {

/// calibration.json content:
///   mu_c, b, nu: {value, error}; alpha: {value, error, fixed}; nu also has method = "linear"
///   nu_linear: {value, error, error_statistical, error_propagated_from_mu_fit, chi2, dof,
///               points_below, points_above}
///   covariance: {parameters: [mu_c, b, alpha, nu], matrix: 4x4}
///   mu_fit: {points, chi2, dof, selection_rounds, correlation, condition_number, message}
///   options, program, units, model, warnings
///   profiles: one row per input: source, tau, P_b, H, Delta, mu, mu_err, Y_b, I, I_err,
///     gamma_dot_inf(_err), ell(_err), covariance_gd_ell, correlation_gd_ell, u_edge, u_center,
///     rms_residual, chi2, dof_effective, points, converged, message, degenerate,
///     edge_nonlinearity, linear_window, nonlinear, in_mu_fit, in_nu_fit, flags
nlohmann::json calibration_json(const StepsResult& r, const StepsOptions& options);
/// The `[rheology]` TOML snippet (law, mu_c, b, alpha, nu) that `nlrheo solve` accepts, from the
/// top-level mu_c, b, alpha, nu {value, error} of a calibration.json (after the non-local fit may
/// have replaced them; nu.method and the others' method are quoted).
std::string rheology_toml(const nlohmann::json& calibration);

}  // namespace nlrheo::calibration
