// The estimators of nu side by side; see include/nlrheo/estimators/nu_estimates.hpp.
#include "nlrheo/estimators/nu_estimates.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo {
namespace {
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// One run's value of the estimator's parameter (nu, or NGF's A: `name`) and its error.
nlohmann::json per_run_row(const std::string& run, double Y_b, double value, double err,
                           const std::string& name = "nu") {
  return {{"run", run}, {"Y_b", num(Y_b)}, {name, num(value)}, {name + "_err", num(err)}};
}

nlohmann::json sinh_lengths(const calibration::StepsResult& r) {
  const double alpha = r.mu_fit.alpha.value;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& p : r.profiles) {
    // Every resolved length is listed (the flagged ones with used = false: they show how the
    // sinh route moves with H and Y_b even where it is not trusted).
    const double l = p.fit.ell, Y = p.Y_b;
    if (!p.fit.converged || p.degenerate || !(l > 0) || Y == 1) continue;
    // l_< = sqrt(nu/(1-Y)), l_> = sqrt(Y nu/(alpha (Y-1))), each solved for nu.
    const double nu = Y < 1 ? l * l * (1 - Y) : l * l * alpha * (Y - 1) / Y;
    nlohmann::json row = per_run_row(p.source, Y, nu, 2 * nu * p.ell_err / l);
    row["used"] = p.in_nu_fit;
    rows.push_back(row);
  }
  std::size_t used = 0;
  for (const auto& p : r.profiles) used += p.in_nu_fit;
  return {{"value", num(r.nu.value)},
          {"error", num(r.nu.error)},
          {"n_profiles", used},
          {"per_run", rows},
          {"note",
           "the paper's route: sinh fits with free gamma_dot_inf, lengths fitted to l_<, l_> (nu_linear; "
           "flagged profiles left out of the value, listed in per_run with used = false). Biased low by "
           "strong buffers even on exact model profiles"}};
}

nlohmann::json bulk_creep(const BulkCreepResult& b) {
  const std::string& a = b.parameter;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : b.runs) {
    nlohmann::json row =
        per_run_row(r.source, r.Y_b, r.converged ? r.nu : NAN, r.converged ? r.total_error() : NAN, a);
    row[a + "_err_statistical"] = num(r.nu_err);
    row[a + "_err_scaled"] = num(r.nu_err_scaled);
    row[a + "_err_law"] = num(r.nu_err_law);
    row["reduced_chi2"] = num(r.reduced_chi2);
    row["dof"] = r.dof;
    row["windows"] = r.windows;
    row["I_edge"] = {num(r.I_lo), num(r.I_hi)};
    row["I_b"] = r.above_yield ? num(r.I_b) : nlohmann::json(0.0);
    row["converged"] = r.converged;
    row["used"] = r.used;
    row["message"] = r.message;
    rows.push_back(row);
  }
  return {{"value", num(b.value)},
          {"error", num(b.error)},
          {"error_scatter", num(b.error_scatter)},
          {"error_law", num(b.error_law)},
          {"chi2_between_runs", num(b.chi2)},
          {"n_profiles", b.n_used},
          {"per_run", rows},
          {"note", b.method}};
}

nlohmann::json whole_profile(const NonlinearFitResult* joint,
                             const std::vector<NonlinearFitResult>* per_run) {
  nlohmann::json rows = nlohmann::json::array();
  if (per_run)
    for (const auto& f : *per_run) {
      const bool ok =
          f.converged && f.values.size() > 0 && !f.profiles.empty() && f.profiles.front().included;
      const Eigen::Index nu = static_cast<Eigen::Index>(f.names.size()) - 1;
      const std::string run = f.profiles.empty() ? std::string() : f.profiles.front().source;
      const double Y = f.profiles.empty() ? NAN : f.profiles.front().Y_b;
      nlohmann::json row =
          per_run_row(run, Y, ok ? f.values[nu] : NAN, ok ? f.errors_scaled_by_reduced_chi2[nu] : NAN);
      row["reduced_chi2"] = num(f.reduced_chi2);
      row["used"] = ok;
      row["converged"] = f.converged;
      row["message"] = f.message;
      rows.push_back(row);
    }
  const bool ok = joint && joint->converged && joint->values.size() > 0;
  const Eigen::Index nu = ok ? static_cast<Eigen::Index>(joint->names.size()) - 1 : 0;
  int n = 0;
  if (joint)
    for (const auto& p : joint->profiles) n += p.included;
  return {
      {"value", ok ? num(joint->values[nu]) : nlohmann::json(nullptr)},
      {"error", ok ? num(joint->errors_scaled_by_reduced_chi2[nu]) : nlohmann::json(nullptr)},
      {"n_profiles", n},
      {"per_run", rows},
      {"note",
       "the whole profiles, buffers and walls included: the full law solved in each profile's P(z) and tau "
       "with local walls, fitted in u (nu_nonlinear; per_run: each profile fitted alone; errors inflated "
       "by sqrt(chi2/dof) when > 1, here and in the combined value)"}};
}
}  // namespace

nlohmann::json bulk_creep_estimate_json(const BulkCreepResult& b) { return bulk_creep(b); }

nlohmann::json nu_estimates_json(const NuEstimatorInputs& in) {
  nlohmann::json j = nlohmann::json::object();
  if (in.steps) j["sinh_lengths"] = sinh_lengths(*in.steps);
  if (in.bulk_creep) j["bulk_creep"] = bulk_creep(*in.bulk_creep);
  if (in.whole_profile || in.whole_per_run)
    j["whole_profile"] = whole_profile(in.whole_profile, in.whole_per_run);
  return j;
}

void choose_nu(nlohmann::json& c, const std::string& choice) {
  const auto& est = c.at("nu_estimates");
  // An estimator "has a value" when value and error are finite and the error positive: a fit
  // that converged with an undetermined nu is no estimate to carry into rheology.toml.
  auto has = [&](const std::string& k) {
    if (!est.contains(k)) return false;
    const auto& v = est[k]["value"];
    const auto& e = est[k].contains("error_scatter") ? est[k]["error_scatter"] : est[k]["error"];
    return v.is_number() && e.is_number() && std::isfinite(v.get<double>()) && e.get<double>() > 0 &&
           std::isfinite(e.get<double>());
  };
  if (choice == "auto") {
    // Today's top level (whole_profile when it converged, else sinh_lengths) is kept; say so.
    const auto& v = c["nu"]["value"];
    if (!(v.is_number() && std::isfinite(v.get<double>())) && has("bulk_creep")) {
      c["nu"] = {{"value", est["bulk_creep"]["value"]},
                 {"error", est["bulk_creep"]["error_scatter"]},
                 {"method", "bulk_creep"},
                 {"estimator", "bulk_creep"},
                 {"why", "auto: the only estimator with a value (whole_profile and sinh_lengths have none)"}};
      return;
    }
    const std::string method = c["nu"].value("method", std::string("linear"));
    c["nu"]["estimator"] = method == "nonlinear" ? "whole_profile" : "sinh_lengths";
    c["nu"]["why"] =
        "auto: whole_profile when its fit converged, else sinh_lengths (the default order; compare "
        "nu_estimates and nu_by_run.png, docs/nu_estimators.md)";
    return;
  }
  if (std::find(nu_estimator_names().begin(), nu_estimator_names().end(), choice) ==
      nu_estimator_names().end())
    throw InputError(
        fmt::format("--nu-estimator = {}: must be auto, sinh_lengths, bulk_creep or whole_profile", choice));
  if (!has(choice)) {
    c["warnings"].push_back(fmt::format("nu estimator '{}' has no value: the top level keeps {}", choice,
                                        c["nu"].value("method", std::string("linear"))));
    choose_nu(c, "auto");
    return;
  }
  c["nu"] = {
      {"value", est[choice]["value"]},
      {"error", est[choice].contains("error_scatter") ? est[choice]["error_scatter"] : est[choice]["error"]},
      {"method", choice},
      {"estimator", choice},
      {"why", "chosen with --nu-estimator"}};
}

}  // namespace nlrheo
