// The pipeline's report: report.md (for people) and pipeline.json (for scripts), both built
// from what the earlier stages wrote (calibration.json, run.json, the prediction rows).
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/pipeline/report.hpp"

namespace nlrheo::pipeline {

namespace fs = std::filesystem;

namespace {

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

double num(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || j.at(key).is_null()) return std::nan("");
  return j.at(key).get<double>();
}

std::string pm(double v, double e) {
  if (!std::isfinite(v)) return "–";
  if (!(e > 0) || !std::isfinite(e)) return fmt::format("{:.4g}", v);
  return fmt::format("{:.4g} ± {:.2g}", v, e);
}

std::string rel(double v, double ref) {
  if (!std::isfinite(v) || !(ref != 0)) return "–";
  return fmt::format("{:+.1f} %", 100 * (v - ref) / ref);
}

// Relaxation length of the calibrated model at Y (PHYSICS.md): l_< below, l_> above yield.
double model_length(const nlohmann::json& cal, double Y) {
  const double nu = cal.at("nu").at("value").get<double>(), alpha = cal.at("alpha").at("value").get<double>();
  if (!std::isfinite(Y) || Y == 1) return std::nan("");
  return Y < 1 ? std::sqrt(nu / (1 - Y)) : std::sqrt(Y * nu / (alpha * (Y - 1)));
}

std::string run_name(const std::string& source) { return fs::path(source).filename().string(); }

void calibrated_section(std::ostringstream& md, const GroupReport& g) {
  const auto& cal = g.calibration;
  const auto* paper = g.group->paper ? &*g.group->paper : nullptr;
  md << "| parameter | this campaign | paper | difference |\n| --- | --- | --- | --- |\n";
  auto row = [&](const char* name, const char* key, double ref) {
    const auto& p = cal.at(key);
    std::string v = pm(num(p, "value"), num(p, "error"));
    if (p.value("fixed", false)) v += " (fixed)";
    md << fmt::format("| {} | {} | {} | {} |\n", name, v, paper ? fmt::format("{:.4g}", ref) : "–",
                      paper ? rel(num(p, "value"), ref) : "–");
  };
  row("mu_c", "mu_c", paper ? paper->mu_c : 0);
  row("b", "b", paper ? paper->b : 0);
  row("alpha", "alpha", paper ? paper->alpha : 0);
  const std::string paper_nu = paper ? (paper->nu_error > 0 ? fmt::format("{:.4g} ± {:.2g}", paper->nu, paper->nu_error)
                                                            : fmt::format("{:.4g}", paper->nu))
                                     : "–";
  auto nu_row = [&](const std::string& name, const nlohmann::json& p) {
    md << fmt::format("| {} | {} | {} | {} |\n", name, pm(num(p, "value"), num(p, "error")), paper_nu,
                      paper ? rel(num(p, "value"), paper->nu) : "–");
  };
  if (cal.contains("nu_estimates")) {
    // Every estimator side by side (docs/nu_estimators.md); per-run values in nu_by_run.png.
    const auto& e = cal.at("nu_estimates");
    const std::pair<const char*, const char*> names[] = {
        {"sinh_lengths", "nu from the sinh-fit lengths l(Y_b) (paper's method)"},
        {"bulk_creep", "nu from the bulk's creep alone (edge rates as boundary data)"},
        {"whole_profile", "nu from the whole profiles, buffers and walls included"}};
    // An estimator without a value says why in words, not as a bare dash.
    const std::map<std::string, std::string> why_none = {
        {"sinh_lengths", "no value: every sinh length is flagged (outside the linear window, degenerate or at "
                         "yield; see the run table)"},
        {"bulk_creep", "no value: no run's bulk determines nu (fit failed, or its error exceeds nu)"},
        {"whole_profile", "no value: the whole-profile fit did not converge (calibration.json nu_nonlinear.message)"}};
    for (const auto& [key, label] : names) {
      if (!e.contains(key)) continue;
      nlohmann::json v = e.at(key);
      if (v.contains("error_scatter")) v["error"] = v["error_scatter"];  // the runs' scatter, when larger
      const bool none = !v["value"].is_number();
      nu_row(fmt::format("{} [{}, {} runs]{}", label, key, v.value("n_profiles", 0),
                         none ? " — " + why_none.at(key) : std::string()),
             v);
    }
  } else {
    if (cal.contains("nu_linear")) nu_row("nu from l(Y_b) (paper's method)", cal.at("nu_linear"));
    if (cal.contains("nu_nonlinear")) nu_row("nu from the full non-linear fit", cal.at("nu_nonlinear"));
  }
  md << fmt::format("\nThe calibrated `nu` (used below and in `rheology.toml`) is the {} estimate ({}). "
                    "A good estimator gives the same nu in every run: see `{}/calibration/nu_by_run.png`.\n\n",
                    cal.at("nu").value("estimator", cal.at("nu").value("method", "linear")),
                    cal.at("nu").value("why", "default"), g.group->name);
  if (cal.contains("divergence")) {
    // The paper's divergence l ~ |Y_b - 1|^(-1/2), checked on the sinh-fit lengths of each side.
    for (const char* side : {"below", "above", "below_all_resolved", "above_all_resolved"}) {
      if (!cal.at("divergence").contains(side)) continue;
      const auto& d = cal.at("divergence").at(side);
      const std::size_t n = d.value("points", std::size_t{0});
      const std::string s(side);
      md << fmt::format("- l ~ |Y_b - 1|^p {} yield{}: {}\n", s.substr(0, 5),
                        s.size() > 5 ? " (every resolved length, nonlinear ones included)" : "",
                        n < 2 ? fmt::format("not determined ({} usable sinh length{})", n, n == 1 ? "" : "s")
                              : fmt::format("p = {} from {} points (paper: -1/2)",
                                            d.at("exponent_error").is_number() ? pm(num(d, "exponent"), num(d, "exponent_error"))
                                                                               : fmt::format("{:.3g} (two points, exact)", num(d, "exponent")),
                                            n));
    }
    md << "\n";
  }

  std::map<std::string, nlohmann::json> pred;
  for (const auto& p : g.predictions) pred[p.value("run", "")] = p;
  md << "Y_b = tau/(mu_c P_b) with the calibrated mu_c; I and l from the paper's sinh fit of the bulk; "
        "l model = l_< or l_> of the calibrated law at Y_b; the prediction compares u over the bins used by the "
        "non-local fit.\n\n";
  md << "| run | Y_b | P_b | tau | I | l (sinh fit) [d] | l model [d] | flags | mu fit | nu fit | prediction rms(u) / chi2 per point |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  // Y_b with the calibrated (top-level) mu_c; calibration.json's rows carry the step-2 one.
  const double mu_c = cal.at("mu_c").at("value").get<double>();
  for (const auto& p : cal.at("profiles")) {
    const std::string name = run_name(p.value("source", ""));
    const double Y_b = num(p, "mu") / mu_c;
    std::string flags;
    for (const auto& f : p.value("flags", nlohmann::json::array())) flags += (flags.empty() ? "" : ", ") + f.get<std::string>();
    std::string prediction = "–";
    if (pred.count(name)) {
      const auto& q = pred[name];
      prediction = q.value("status", "") == "flowing"
                       ? fmt::format("{:.3g} / {:.3g}", num(q, "rms_u"), num(q, "chi2_per_point"))
                       : q.value("status", "failed");
    }
    md << fmt::format("| {} | {:.3f} | {:.3f} | {:.4f} | {} | {} | {:.3g} | {} | {} | {} | {} |\n", name,
                      Y_b, num(p, "P_b"), num(p, "tau"), pm(num(p, "I"), num(p, "I_err")),
                      pm(num(p, "ell"), num(p, "ell_err")), model_length(cal, Y_b),
                      flags.empty() ? "–" : flags, p.value("in_mu_fit", false) ? "yes" : "no",
                      p.value("in_nu_fit", false) ? "yes" : "no", prediction);
  }
  if (cal.contains("window_scan") && !cal.at("window_scan").empty()) {
    md << fmt::format("\nThe non-local fit repeated with other comparison windows (u compared farther than w from the "
                      "walls; the calibration uses w = {:g} d). Values that move with w mean the model does not "
                      "describe the profiles near the walls:\n\n",
                      cal.at("options").value("wall_exclusion", 1.0));
    md << "| w [d] | mu_c | b | alpha | nu | chi2 / dof |\n| --- | --- | --- | --- | --- | --- |\n";
    for (const auto& r : cal.at("window_scan")) {
      auto cell = [&](const char* k) {
        return r.contains(k) ? pm(num(r.at(k), "value"), num(r.at(k), "error")) : std::string("(fixed)");
      };
      md << fmt::format("| {:g} | {} | {} | {} | {} | {:.4g} / {}{} |\n", num(r, "wall_exclusion"), cell("mu_c"), cell("b"),
                        cell("alpha"), cell("nu"), num(r, "chi2"), r.value("dof", 0), r.value("converged", false) ? "" : " (not converged)");
    }
  }
  const fs::path rel_cal = fs::path(g.group->name) / "calibration";
  md << fmt::format("\n![mu(I)]({0}/mu_I.png)\n![l(Y_b)]({0}/ell_Y.png)\n![sinh fits]({0}/profiles.png)\n", rel_cal.string());
  if (!g.predictions.empty())
    md << fmt::format("![DEM and continuum]({}/predictions/predictions.png)\n", g.group->name);
}

void study_section(std::ostringstream& md, const GroupReport& g) {
  md << "Uniform shear, mu = tau/P at the walls, I = bulk shear rate d / sqrt(P/rho) (block errors); "
        "cost = CPU seconds of the stepping loop.\n\n"
     << "| run | k_n/P | mu_p | I | mu | dt | steps | cost [s] |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : g.study)
    md << fmt::format("| {} | {:g} | {:g} | {} | {} | {:.3g} | {} | {:.3g} |\n", r.value("run", ""), num(r, "kn_over_P"),
                      num(r, "mu_p"), pm(num(r, "I"), num(r, "I_err")), pm(num(r, "mu"), num(r, "mu_err")), num(r, "dt"),
                      r.value("steps", 0ULL), num(r, "stepping_seconds"));
}

}  // namespace

nlohmann::json write_report(const ReportInput& in) {
  const Campaign& c = *in.campaign;
  std::ostringstream md;
  md << "# nlrheo pipeline report\n\n";
  if (!c.title.empty()) md << c.title << "\n\n";
  md << fmt::format("Campaign `{}`, program nlrheo {} ({}), written {}, {} hardware threads. Units d = rho = 1, "
                    "stresses in P_w, time in d sqrt(rho/P_w).\n\n",
                    c.source_name, kVersion, kGitRevision, utc_now(), std::thread::hardware_concurrency());
  nlohmann::json j;
  j["program"] = {{"name", "nlrheo pipeline"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["campaign"] = {{"source", c.source_name}, {"title", c.title}};
  j["written"] = utc_now();
  j["groups"] = nlohmann::json::array();
  for (const auto& g : in.groups) {
    md << "## " << g.group->name << "\n\n";
    nlohmann::json gj = {{"name", g.group->name}, {"scene", g.group->scene}, {"calibrate", g.group->calibrate}};
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& d : g.run_dirs) runs.push_back(d.string());
    gj["runs"] = runs;
    if (g.group->paper) {
      const auto& p = *g.group->paper;
      gj["paper"] = {{"mu_c", p.mu_c}, {"b", p.b}, {"alpha", p.alpha}, {"nu", p.nu}, {"nu_error", p.nu_error}};
    }
    if (g.group->calibrate) {
      if (g.calibrated) {
        calibrated_section(md, g);
        nlohmann::json v;
        for (const char* k : {"mu_c", "b", "alpha", "nu", "nu_linear", "nu_nonlinear"})
          if (g.calibration.contains(k)) v[k] = g.calibration.at(k);
        if (g.calibration.contains("nu_estimates"))  // the combined values; per run in calibration.json
          for (const auto& [name, e] : g.calibration.at("nu_estimates").items())
            v["nu_estimates"][name] = {{"value", e.at("value")}, {"error", e.value("error_scatter", e.at("error"))},
                                       {"n_profiles", e.at("n_profiles")}};
        gj["calibration"] = v;
        gj["calibration_file"] = (fs::path(g.group->name) / "calibration" / "calibration.json").string();
        gj["predictions"] = g.predictions;
      } else {
        md << "No calibration: " << g.calibration_error << "\n";
        gj["calibration_error"] = g.calibration_error;
      }
    } else {
      study_section(md, g);
      gj["study"] = g.study;
    }
    md << "\n";
    j["groups"].push_back(gj);
  }
  if (!in.warnings.empty()) {
    md << "## Warnings\n\n";
    for (const auto& w : in.warnings) md << "- " << w << "\n";
  }
  j["warnings"] = in.warnings;
  io::write_file_atomic(in.out / "report.md", md.str());
  io::write_file_atomic(in.out / "pipeline.json", io::to_json_text(j));
  return j;
}

}  // namespace nlrheo::pipeline
