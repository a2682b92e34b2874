#pragma once
/// The estimators of nu side by side (issue 14; docs/nu_estimators.md), as calibration.json's
/// `nu_estimates`:
///   sinh_lengths   the paper's route: sinh-fit lengths l(Y_b) fitted to l_<, l_> (nu_linear);
///                  per run nu = l^2 (1 - Y_b) below yield, l^2 alpha (Y_b - 1)/Y_b above
///   bulk_creep     the bulk alone, its edges' measured rates as boundary data (bulk_creep_fit.hpp)
///   whole_profile  the whole profiles, buffers and walls included (nonlinear_fit.hpp): the
///                  combined value is the joint fit of all profiles; per run, the same fit of
///                  each profile alone
/// Each: {value, error, n_profiles, per_run: [{run, Y_b, nu, nu_err}], note} (+ estimator
/// details). A good estimator gives per-run values flat in Y_b and independent of H.
///
/// The top-level nu: the estimator named by `choice` ("sinh_lengths", "bulk_creep",
/// "whole_profile"), or with "auto" the order of earlier releases, whole_profile when its fit
/// converged, else sinh_lengths, and bulk_creep only when neither has a value (nu.why says
/// which and why; docs/nu_estimators.md).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibrate_steps.hpp"
#include "nlrheo/estimators/bulk_creep_fit.hpp"
#include "nlrheo/estimators/nonlinear_fit.hpp"

namespace nlrheo {

inline const std::vector<std::string>& nu_estimator_names() {
  static const std::vector<std::string> names{"sinh_lengths", "bulk_creep", "whole_profile"};
  return names;
}

struct NuEstimatorInputs {
  const calibration::StepsResult* steps = nullptr;                 ///< sinh fits and nu_linear
  const BulkCreepResult* bulk_creep = nullptr;                     ///< may be null (not run)
  const NonlinearFitResult* whole_profile = nullptr;               ///< the joint fit; may be null
  const std::vector<NonlinearFitResult>* whole_per_run = nullptr;  ///< one per profile, may be null
};

nlohmann::json nu_estimates_json(const NuEstimatorInputs& in);

/// One bulk_creep entry of the above: {value, error, error_scatter, error_law, chi2_between_runs,
/// n_profiles, per_run, note}, the per-run keys named after b.parameter (nu_err_law, or A_err_law
/// for NGF's A: ngf_estimates.hpp).
nlohmann::json bulk_creep_estimate_json(const BulkCreepResult& b);

/// Sets calibration.json's top-level nu {value, error, method, estimator, why} from
/// nu_estimates by `choice` (see the header); the chosen estimator's value must be finite,
/// else the next of the auto order is taken and a warning says so.
void choose_nu(nlohmann::json& calibration, const std::string& choice);

}  // namespace nlrheo
