// NGF's amplitude from sinh-fit lengths (include/nlrheo/calibration/ngf_fit.hpp).
#include "nlrheo/calibration/ngf_fit.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace nlrheo::calibration {

NgfAmplitudeFit fit_ngf_amplitude(const std::vector<ProfileResult>& profiles, double mu_s, double mu_s_err) {
  NgfAmplitudeFit f;
  double sw = 0, swa = 0;
  std::vector<double> dA_k, dlnw_k;  // d A_k / d mu_s and d ln w_k / d mu_s (the header's forms)
  for (const auto& p : profiles) {
    const double dmu = std::fabs(p.mu - mu_s);
    if (!p.in_nu_fit || !(p.fit.ell > 0) || !(dmu > 0)) continue;
    const double A = p.fit.ell * std::sqrt(dmu);
    const double rel = std::hypot(p.ell_err / p.fit.ell, p.mu_err / (2 * dmu));
    const double err = A * rel;
    f.sources.push_back(p.source), f.mu.push_back(p.mu), f.ell.push_back(p.fit.ell);
    f.A_k.push_back(A), f.A_k_err.push_back(err);
    const double s_k = p.mu - mu_s, c_k = 0.25 * p.mu_err * p.mu_err;
    dA_k.push_back(-A / (2 * s_k));
    dlnw_k.push_back(err > 0 ? 1 / s_k - 2 * c_k * std::copysign(1.0, s_k) / (dmu * dmu * dmu * rel * rel)
                             : 0.0);
    // A point without an error (exact synthetic lengths) gets unit weight relative to the others.
    const double w = err > 0 ? 1 / (err * err) : 1.0;
    sw += w, swa += w * A;
  }
  const std::size_t n = f.A_k.size();
  if (n == 0) {
    f.A = f.A_err = f.A_err_internal = f.A_err_scatter = std::numeric_limits<double>::quiet_NaN();
    return f;
  }
  f.A = swa / sw;
  f.A_err_internal = 1 / std::sqrt(sw);
  double sdA = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double w = f.A_k_err[k] > 0 ? 1 / (f.A_k_err[k] * f.A_k_err[k]) : 1.0;
    sdA += w * (dA_k[k] + dlnw_k[k] * (f.A_k[k] - f.A));
  }
  f.dA_dmu_s = sdA / sw;
  f.A_err_law = std::fabs(f.dA_dmu_s) * mu_s_err;
  for (std::size_t k = 0; k < n; ++k) {
    const double w = f.A_k_err[k] > 0 ? 1 / (f.A_k_err[k] * f.A_k_err[k]) : 1.0;
    f.chi2 += w * (f.A_k[k] - f.A) * (f.A_k[k] - f.A);
  }
  f.A_err_scatter = n >= 2 ? f.A_err_internal * std::sqrt(f.chi2 / static_cast<double>(n - 1))
                           : std::numeric_limits<double>::quiet_NaN();
  f.A_err = n >= 2 ? std::max(f.A_err_internal, f.A_err_scatter) : f.A_err_internal;
  return f;
}

nlohmann::json ngf_calibration_json(const NgfAmplitudeFit& fit, double mu_s, double mu_s_err, double b,
                                    double b_err) {
  using nlohmann::json;
  auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json runs = json::array();
  for (std::size_t k = 0; k < fit.A_k.size(); ++k)
    runs.push_back({{"source", fit.sources[k]},
                    {"mu", fit.mu[k]},
                    {"ell", fit.ell[k]},
                    {"A", fit.A_k[k]},
                    {"A_err", num(fit.A_k_err[k])}});
  return {{"model", "ngf"},
          {"A",
           {{"value", num(fit.A)},
            {"error", num(fit.A_err)},
            {"error_law", num(fit.A_err_law)},
            {"error_total", num(std::hypot(fit.A_err, fit.A_err_law))},
            {"dA_dmu_s", num(fit.dA_dmu_s)},
            {"error_internal", num(fit.A_err_internal)},
            {"error_scatter", num(fit.A_err_scatter)},
            {"chi2", fit.chi2},
            {"n_profiles", fit.A_k.size()},
            {"method", "sinh_lengths: A_k = l_k sqrt(|mu_k - mu_s|), weighted mean"}}},
          {"mu_s", {{"value", mu_s}, {"error", num(mu_s_err)}, {"method", "mu(I) fit with alpha = 1"}}},
          {"b", {{"value", b}, {"error", num(b_err)}, {"method", "mu(I) fit with alpha = 1"}}},
          {"per_run", runs},
          {"note",
           "A is the sinh_lengths estimate (error: statistical; error_law: mu_s's error, propagated after "
           "the mean); A_estimates, where present, holds every estimator of A side by side "
           "(docs/nu_estimators.md#ngf)"}};
}

std::string ngf_rheology_toml(const nlohmann::json& ngf, const std::string& header) {
  return fmt::format("# {}\n[rheology]\nmodel = \"ngf\"\nA = {:.17g}\nmu_s = {:.17g}\nb = {:.17g}\n", header,
                     ngf["A"]["value"].get<double>(), ngf["mu_s"]["value"].get<double>(),
                     ngf["b"]["value"].get<double>());
}

}  // namespace nlrheo::calibration
