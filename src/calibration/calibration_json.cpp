// calibration.json and rheology.toml; see include/nlrheo/calibration/calibration_json.hpp.
#include "nlrheo/calibration/calibration_json.hpp"

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"

namespace nlrheo::calibration {

namespace {
nlohmann::json estimate(const ParamEstimate& e) { return {{"value", e.value}, {"error", e.error}}; }

nlohmann::json bootstrap_json(const BootstrapFit& b) {
  return {{"resamples", b.resamples},
          {"converged", b.converged},
          {"ell_err", b.ell_err},
          {"gamma_dot_inf_err", b.gamma_dot_inf_err},
          {"ell_p16", b.ell_p16},
          {"ell_p84", b.ell_p84},
          {"gamma_dot_inf_p16", b.gamma_dot_inf_p16},
          {"gamma_dot_inf_p84", b.gamma_dot_inf_p84},
          {"ell_sd", b.ell_sd},
          {"gamma_dot_inf_sd", b.gamma_dot_inf_sd},
          {"errors", "half the 16-84 percentile range"}};
}
}  // namespace

nlohmann::json calibration_json(const StepsResult& r, const StepsOptions& options) {
  nlohmann::json j;
  j["program"] = {{"name", "nlrheo calibrate"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["units"] =
      "d = rho = 1 (or the metadata's d, rho); mu, Y_b dimensionless; ell in d; gamma_dot in sqrt(P_b/rho)/d";
  j["model"] =
      "mu(I) = mu_c + b I^alpha; l_< = sqrt(nu/(1-Y_b)), l_> = sqrt(Y_b nu/(alpha (Y_b-1))) (Bouzid et al. "
      "2013)";
  j["mu_c"] = estimate(r.mu_fit.mu_c);
  j["b"] = estimate(r.mu_fit.b);
  j["alpha"] = estimate(r.mu_fit.alpha);
  j["alpha"]["fixed"] = options.fixed_alpha.has_value();
  if (options.given_law)  // the law is data here, not a result
    for (const char* k : {"mu_c", "b", "alpha"})
      j[k]["method"] = "given", j[k]["source"] = options.given_law_source;
  // An undetermined fit's formal errors are tight and meaningless: withheld, the reason in words
  // (the formal value kept beside it for whoever wants it).
  if (!r.mu_fit_not_determined.empty())
    for (const char* k : {"mu_c", "b", "alpha"}) {
      if (k == std::string("alpha") && options.fixed_alpha) continue;
      j[k]["error_formal"] = j[k]["error"];
      j[k]["error"] = nullptr;
      j[k]["not_determined"] = "mu(I) fit: " + r.mu_fit_not_determined;
    }
  j["nu"] = estimate(r.nu);
  j["nu"]["method"] = "linear";
  j["nu_linear"] = {{"value", r.nu.value},
                    {"error", r.nu.error},
                    {"error_statistical", r.nu_error_statistical},
                    {"error_propagated_from_mu_fit", r.nu_error_propagated},
                    {"chi2", r.nu_fit.chi2},
                    {"dof", r.nu_fit.dof},
                    {"points_below", r.nu_fit.points_below},
                    {"points_above", r.nu_fit.points_above},
                    {"note",
                     "fit of the sinh-fit lengths to l_<, l_> (linear response); flagged profiles excluded "
                     "unless include_degenerate"}};
  auto divergence = [](const DivergenceFit& d) {
    const bool ok = d.points >= 2;
    return nlohmann::json{
        {"points", d.points},
        {"exponent", ok ? nlohmann::json(d.exponent) : nlohmann::json()},
        {"exponent_error", ok && d.points > 2 ? nlohmann::json(d.exponent_err) : nlohmann::json()},
        {"prefactor", ok ? nlohmann::json(d.prefactor) : nlohmann::json()},
        {"chi2", ok ? nlohmann::json(d.chi2) : nlohmann::json()}};
  };
  j["divergence"] = {{"below", divergence(r.divergence_below)},
                     {"above", divergence(r.divergence_above)},
                     {"below_all_resolved", divergence(r.divergence_below_resolved)},
                     {"above_all_resolved", divergence(r.divergence_above_resolved)},
                     {"expected_exponent", -0.5},
                     {"note",
                      "l ~ |Y_b - 1|^exponent, weighted line in log-log through the points used for "
                      "nu_linear on each side (*_all_resolved: every converged, non-degenerate length, the "
                      "nonlinear flag ignored); above yield l sqrt(alpha/Y_b), the pure power in l_>"}};
  nlohmann::json m = nlohmann::json::array();
  for (int a = 0; a < 4; ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (int b = 0; b < 4; ++b) row.push_back(r.covariance(a, b));
    m.push_back(row);
  }
  j["covariance"] = {{"parameters", {"mu_c", "b", "alpha", "nu"}}, {"matrix", m}};
  std::size_t in_mu = 0;
  for (const auto& p : r.profiles) in_mu += p.in_mu_fit;
  j["mu_fit"] = {
      {"points", in_mu},
      {"chi2", r.mu_fit.chi2},
      {"dof", r.mu_fit.dof},
      {"selection_rounds", r.selection_rounds},
      {"correlation",
       {{"mu_c_b", r.mu_fit.correlation_mu_c_b},
        {"mu_c_alpha", r.mu_fit.correlation_mu_c_alpha},
        {"b_alpha", r.mu_fit.correlation_b_alpha}}},
      {"condition_number", r.mu_fit.condition_number},
      {"determined", r.mu_fit_not_determined.empty()},
      {"why_not_determined",
       r.mu_fit_not_determined.empty() ? nlohmann::json() : nlohmann::json(r.mu_fit_not_determined)},
      {"biased_points", r.mu_fit_biased_points},
      {"message", r.mu_fit.message},
      {"selection", options.given_law     ? "none: mu(I) given (" + options.given_law_source + ")"
                    : options.all_flowing ? "every usable profile (all_flowing)"
                                          : "grown from the n_free+1 points of highest mu, adding the next "
                                            "by mu while it lies above the current fit's mu_c"}};
  j["options"] = {
      {"alpha", options.fixed_alpha ? nlohmann::json(*options.fixed_alpha) : nlohmann::json("free")},
      {"all_flowing", options.all_flowing},
      {"include_degenerate", options.include_degenerate},
      {"linear_window_max", options.linear_window_max}};
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& p : r.profiles) {
    const auto& f = p.fit;
    rows.push_back({{"source", p.source},
                    {"tau", p.tau},
                    {"P_b", p.P_b},
                    {"H", p.H},
                    {"Delta", p.Delta},
                    {"mu", p.mu},
                    {"mu_err", p.mu_err},
                    {"Y_b", p.Y_b},
                    {"I", p.I},
                    {"I_err", p.I_err},
                    {"gamma_dot_inf", f.gamma_dot_inf},
                    {"gamma_dot_inf_err", p.gamma_dot_inf_err},
                    {"ell", f.ell},
                    {"ell_err", p.ell_err},
                    {"u_err_kind", p.u_err_kind},
                    {"fit_errors", {{"gamma_dot_inf_err", f.gamma_dot_inf_err}, {"ell_err", f.ell_err}}},
                    {"bootstrap", bootstrap_json(p.bootstrap)},
                    {"covariance_gd_ell", f.covariance},
                    {"correlation_gd_ell", f.correlation},
                    {"u_edge", f.u_edge},
                    {"u_center", f.u_center},
                    {"rms_residual", f.rms_residual},
                    {"chi2", f.chi2},
                    {"dof_effective", f.dof_effective},
                    {"points", f.points},
                    {"converged", f.converged},
                    {"message", f.message},
                    {"degenerate", p.degenerate},
                    {"edge_nonlinearity", f.edge_nonlinearity},
                    {"linear_window", p.linear_window},
                    {"nonlinear", p.nonlinear},
                    {"in_mu_fit", p.in_mu_fit},
                    {"in_nu_fit", p.in_nu_fit},
                    {"linear_bulk", p.linear_bulk},
                    {"flags", p.flags}});
  }
  j["profiles"] = rows;
  j["warnings"] = r.warnings;
  return j;
}

std::string rheology_toml(const nlohmann::json& c) {
  auto value = [&](const char* k) { return c.at(k).at("value").get<double>(); };
  auto error = [&](const char* k) {
    const auto& e = c.at(k).at("error");
    return e.is_number() ? fmt::format("{:.3g}", e.get<double>()) : std::string("not determined");
  };
  auto method = [&](const char* k) {
    return c.at(k).contains("method") ? c.at(k).at("method").get<std::string>()
                                      : std::string("local mu(I) fit");
  };
  return fmt::format(
      "# nlrheo calibrate {} ({}): paste into a scene, or pass each key with --set rheology.KEY=VALUE\n"
      "# errors (1 sigma): mu_c {}, b {}, alpha {}, nu {}\n"
      "# methods: mu_c, b, alpha: {}; nu: {}\n"
      "[rheology]\nlaw = \"power\"\nmu_c = {:.17g}\nb = {:.17g}\nalpha = {:.17g}\nnu = {:.17g}\n",
      kVersion, kGitRevision, error("mu_c"), error("b"), error("alpha"), error("nu"), method("mu_c"),
      method("nu"), value("mu_c"), value("b"), value("alpha"), value("nu"));
}

}  // namespace nlrheo::calibration
