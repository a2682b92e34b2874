#pragma once
/// NGF's amplitude A from the sinh-fit lengths of shear-cell profiles (issue 17; the model:
/// docs/physics.md#ngf). NGF's decay length is xi = A d / sqrt(|mu - mu_s|) on both sides of
/// yield, so every profile whose length is usable for nu (ProfileResult::in_nu_fit) gives
///
///   A_k = l_k sqrt(|mu_k - mu_s|),   sigma_k / A_k = sqrt((sigma_l/l)^2 + (sigma_mu / (2 |mu_k - mu_s|))^2),
///
/// and A is their weighted mean. Its error is the larger of the internal one (1/sqrt(sum w))
/// and the scatter's (sqrt(chi2/(n - 1)) times it; n >= 2), as for nu's estimators. mu_s and b
/// are the gradient law's mu_c and b fitted with alpha = 1 (NGF's local law is mu_s + b I).
///
/// mu_s's error (issue 17): it moves every A_k together (through |mu_k - mu_s| and through the
/// weights), so it is propagated after the weighted mean, not into the A_k: dA/dmu_s in closed
/// form, A_err_law = |dA/dmu_s| mu_s_err (b does not enter the lengths' A). With the weights w_k
/// = 1/sigma_k^2 and s_k = mu_k - mu_s,
///   dA_k/dmu_s = -A_k / (2 s_k),
///   d ln w_k/dmu_s = 1/s_k - 2 c_k sgn(s_k) / (|s_k|^3 rel_k^2),  c_k = (sigma_mu,k / 2)^2,
///   dA/dmu_s = sum w_k (dA_k/dmu_s + d ln w_k/dmu_s (A_k - A)) / sum w_k.
///
/// This is the `sinh_lengths` estimator of A; `bulk_creep` (NGF solved across the bulk) is in
/// estimators/ngf_estimates.hpp, which builds calibration.json's whole ngf block.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibrate_steps.hpp"

namespace nlrheo::calibration {

struct NgfAmplitudeFit {
  double A = 0, A_err = 0;  ///< weighted mean and its error (NaN when no point)
  double A_err_internal = 0, A_err_scatter = 0, chi2 = 0;
  double dA_dmu_s = 0, A_err_law = 0;  ///< mu_s's error propagated after the mean (see above)
  std::vector<std::string> sources;    ///< the profiles used
  std::vector<double> mu, ell, A_k, A_k_err;
};

/// The fit above over the profiles' in_nu_fit points; mu_s > 0, mu_s_err >= 0 its error. No
/// usable point: A = NaN.
NgfAmplitudeFit fit_ngf_amplitude(const std::vector<ProfileResult>& profiles, double mu_s,
                                  double mu_s_err = 0);

/// calibration.json's "ngf" object: A (the sinh value: error, error_law, error_total), mu_s, b
/// with errors, the estimator and the per-run values.
nlohmann::json ngf_calibration_json(const NgfAmplitudeFit& fit, double mu_s, double mu_s_err, double b,
                                    double b_err);

/// A rheology.toml holding the NGF [rheology] table (model = "ngf", A, mu_s, b) of that json.
std::string ngf_rheology_toml(const nlohmann::json& ngf, const std::string& header);

}  // namespace nlrheo::calibration
