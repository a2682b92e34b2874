// One calibration (steps 1-4) and its output folder; see include/nlrheo/solvers/calibration_run.hpp.
#include "nlrheo/solvers/calibration_run.hpp"

#include <cmath>

#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"

namespace nlrheo {

namespace {

nlohmann::json window_scan(const Calibration& c, NonlinearFitOptions no, const std::vector<double>& exclusions) {
  nlohmann::json rows = nlohmann::json::array();
  const Rheology start = c.nonlinear.converged ? c.nonlinear.rheology : Rheology{};
  if (!c.nonlinear.converged) return rows;
  for (double w : exclusions) {
    no.model.wall_exclusion = w;
    const NonlinearFitResult f = fit_nonlinear(c.profiles, start, no);
    nlohmann::json row = {{"wall_exclusion", w}, {"converged", f.converged}, {"chi2", f.chi2}, {"dof", f.dof},
                          {"points", f.points}};
    for (std::size_t a = 0; a < f.names.size(); ++a) {
      const auto ia = static_cast<Eigen::Index>(a);
      row[f.names[a]] = {{"value", f.values[ia]}, {"error", f.errors[ia]}};
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

Calibration run_calibration(std::vector<calibration::ProfileData> profiles, const CalibrationOptions& options) {
  Calibration c;
  c.profiles = std::move(profiles);
  calibration::CampaignOptions steps = options.steps;
  // The non-local fit can still estimate nu; with mu_only nu is not asked for.
  steps.allow_missing_nu = options.nonlinear || options.mu_only;
  const bool nonlinear = options.nonlinear && !options.mu_only;
  c.steps = calibration::calibrate(c.profiles, steps);
  c.json = calibration::campaign_json(c.steps, steps);

  if (nonlinear) {
    NonlinearFitOptions no;
    no.parameters = options.nonlinear_parameters;
    no.fix_alpha = steps.fixed_alpha.has_value();
    no.model.wall_exclusion = options.wall_exclusion;
    no.model.measured_pressure = !options.analytic_pressure;
    const auto& r = c.steps;
    const Rheology start{PowerLaw{r.mu_fit.mu_c.value, r.mu_fit.b.value, r.mu_fit.alpha.value},
                         r.nu.value > 0 && std::isfinite(r.nu.value) ? r.nu.value : options.start_nu};
    std::vector<Rheology> starts{start};
    for (const auto& s : options.extra_starts) starts.push_back(s);
    nlohmann::json tried = nlohmann::json::array();
    std::size_t best = 0;
    std::vector<NonlinearFitResult> fits;
    for (std::size_t k = 0; k < starts.size(); ++k) {
      Rheology s0 = starts[k];
      // A fixed alpha stays fixed whatever the start says.
      if (steps.fixed_alpha) std::get<PowerLaw>(s0.law).alpha = *steps.fixed_alpha;
      fits.push_back(fit_nonlinear(c.profiles, s0, no));
      const auto& f = fits.back();
      const auto& law = std::get<PowerLaw>(s0.law);
      tried.push_back({{"start", {{"mu_c", law.mu_c}, {"b", law.b}, {"alpha", law.alpha}, {"nu", s0.nu}}},
                       {"from", k == 0 ? "steps 1-3" : "extra start"}, {"converged", f.converged}, {"chi2", f.chi2}});
      const auto& b = fits[best];
      if (k > 0 && f.converged && (!b.converged || f.chi2 < b.chi2)) best = k;
    }
    c.nonlinear = std::move(fits[best]);
    apply_nonlinear_fit(c.json, c.nonlinear);
    c.json["nu_nonlinear"]["starts"] = tried;
    c.json["nu_nonlinear"]["start_used"] = best;
    if (!options.window_scan.empty()) c.json["window_scan"] = window_scan(c, no, options.window_scan);
  }
  c.json["options"]["nonlinear"] =
      !nonlinear ? "off" : (options.nonlinear_parameters == NonlinearFitParameters::All ? "all" : "nu");
  c.json["options"]["mu_only"] = options.mu_only;
  c.json["options"]["wall_exclusion"] = options.wall_exclusion;
  c.json["options"]["pressure"] = options.analytic_pressure ? "analytic" : "measured where available";
  const auto& nu = c.json["nu"]["value"];
  if (options.mu_only) {
    c.json["nu"] = {{"value", nullptr}, {"error", nullptr}, {"method", "none (mu_only)"}};
  } else if (!nu.is_number() || !std::isfinite(nu.get<double>()))
    throw NumericalError("no estimate of nu: no profile usable for the linear estimate and the non-local fit did not "
                         "converge (" + c.nonlinear.message + "); --mu-only fits mu(I) alone");

  c.plot_data = nlohmann::json::array();
  const auto& nl = c.nonlinear;
  for (const auto& p : c.profiles) {
    nlohmann::json row = {{"source", p.source}, {"z", p.z}, {"u", p.u}, {"u_err", p.u_err}, {"H", p.H}};
    for (std::size_t i = 0; i < nl.predictions.size(); ++i) {
      const auto& pred = nl.predictions[i];
      if (nl.profiles[i].source != p.source || pred.status != FlowStatus::Flowing) continue;
      std::vector<double> mz, mu;  // every 5th node is plenty for a plot
      for (std::size_t j = 0; j < pred.z.size(); j += 5) mz.push_back(pred.z[j]), mu.push_back(pred.u[j]);
      row["model_z"] = mz, row["model_u"] = mu;
    }
    c.plot_data.push_back(row);
  }
  return c;
}

std::vector<std::string> write_calibration(const std::filesystem::path& dir, const Calibration& c, bool plot) {
  std::vector<std::string> warnings;
  io::ensure_directory(dir);
  io::write_file_atomic(dir / "calibration.json", io::to_json_text(c.json));
  io::write_file_atomic(dir / "profiles_data.json", io::to_json_text(c.plot_data));
  const auto& nu = c.json["nu"]["value"];
  if (nu.is_number() && std::isfinite(nu.get<double>()))
    io::write_file_atomic(dir / "rheology.toml", calibration::rheology_toml(c.json));
  else {
    // A rheology.toml left from an earlier calibration in this folder would contradict this one.
    std::filesystem::remove(dir / "rheology.toml");
    warnings.push_back("rheology.toml not written: the calibration has no nu (mu(I) only)");
  }
  if (plot) {
    const auto r = io::run_plot("calibration", {(dir / "calibration.json").string(), (dir / "profiles_data.json").string(),
                                                dir.string()});
    if (!r.ok) warnings.push_back(r.message);
  }
  return warnings;
}

}  // namespace nlrheo
