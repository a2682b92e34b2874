// NGF's A by the estimators of nu; see include/nlrheo/solvers/ngf_estimates.hpp.
#include "nlrheo/solvers/ngf_estimates.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/calibration/ngf_fit.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/solvers/bulk_law.hpp"
#include "nlrheo/solvers/nu_estimates.hpp"

namespace nlrheo {
namespace {
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json sinh_entry(const calibration::NgfAmplitudeFit& f, double mu_s) {
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t k = 0; k < f.A_k.size(); ++k)
    rows.push_back({{"run", f.sources[k]},
                    {"Y_b", f.mu[k] / mu_s},
                    {"A", f.A_k[k]},
                    {"A_err", num(f.A_k_err[k])},
                    {"ell", f.ell[k]}});
  return {
      {"value", num(f.A)},
      {"error", num(std::hypot(f.A_err, f.A_err_law))},
      {"error_statistical", num(f.A_err)},
      {"error_law", num(f.A_err_law)},
      {"n_profiles", f.A_k.size()},
      {"per_run", rows},
      {"note",
       "A_k = l_k sqrt(|mu_k - mu_s|) from the sinh-fit lengths usable for nu, weighted mean; statistical "
       "error the larger of the internal and the scatter's; mu_s's error propagated after the mean "
       "(error_law). Linear response only, as for nu: biased by strong buffers"}};
}
}  // namespace

nlohmann::json ngf_calibration_block(const calibration::StepsResult& steps,
                                     const std::vector<calibration::ProfileData>& profiles,
                                     const NgfEstimatorOptions& o, BulkCreepResult* bulk_out) {
  const auto& mf = steps.mu_fit;
  if (mf.alpha.value != 1)
    throw InputError(fmt::format(
        "NGF estimators: the mu(I) fit has alpha = {}: NGF's local law needs alpha = 1", mf.alpha.value));
  const double mu_s = mf.mu_c.value;
  const auto sinh = calibration::fit_ngf_amplitude(steps.profiles, mu_s, mf.mu_c.error);
  nlohmann::json j = calibration::ngf_calibration_json(sinh, mu_s, mf.mu_c.error, mf.b.value, mf.b.error);
  j["A_estimates"]["sinh_lengths"] = sinh_entry(sinh, mu_s);
  if (o.bulk_creep) {
    BulkCreepOptions bo = o.bulk_creep_options;
    bo.start_nu = std::isfinite(sinh.A) && sinh.A > 0 ? sinh.A : std::sqrt(bo.start_nu * mu_s);
    const PowerLaw law{mu_s, mf.b.value, 1.0};
    BulkCreepResult b = fit_bulk_creep_all(profiles, law, mf.covariance, bo, ngf_bulk_law());
    j["A_estimates"]["bulk_creep"] = bulk_creep_estimate_json(b);
    if (bulk_out) *bulk_out = std::move(b);
  }
  return j;
}

}  // namespace nlrheo
