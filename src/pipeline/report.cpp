// The pipeline's report: report.md (for people) and pipeline.json (for scripts), both built
// from what the earlier stages wrote (calibration.json, run.json, the prediction rows).
//
// report.md reads from the answer to the detail: (1) the calibrated parameters against the
// paper's, (2) the figures, (3) the runs whose fits failed or were left out, once each and in
// words, (4) per-run tables. A number that does not exist is never printed as a huge error: the
// table shows "–" and section (3) says why.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/pipeline/joint_calibration.hpp"
#include "nlrheo/pipeline/model_comparison.hpp"
#include "nlrheo/pipeline/predict_incline.hpp"
#include "nlrheo/pipeline/report.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

double num(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j.at(key).is_number()) return std::nan("");
  return j.at(key).get<double>();
}

std::string pm(double v, double e) {
  if (!std::isfinite(v)) return "–";
  if (!(e > 0) || !std::isfinite(e)) return fmt::format("{:.4g}", v);
  return fmt::format("{:.4g} ± {:.2g}", v, e);
}

// "−9.6 % (8.3 σ)": the relative difference, and in standard errors when there is one.
std::string difference(double v, double e, double ref, double ref_err = 0) {
  if (!std::isfinite(v) || !(ref != 0)) return "–";
  std::string s = fmt::format("{:+.1f} %", 100 * (v - ref) / ref);
  const double sigma = std::hypot(std::isfinite(e) ? e : 0.0, ref_err);
  if (sigma > 0) s += fmt::format(" ({:.1f} σ)", std::fabs(v - ref) / sigma);
  return s;
}

std::string run_name(const std::string& source) { return fs::path(source).filename().string(); }

const GroupReport* find_group(const ReportInput& in, const std::string& name) {
  for (const auto& g : in.groups)
    if (g.group->name == name) return &g;
  return nullptr;
}

bool has_flag(const json& profile, const std::string& f) {
  for (const auto& x : profile.value("flags", json::array()))
    if (x == f) return true;
  return false;
}

// The estimators of nu in report order (auto's: docs/nu_estimators.md), with what each measures in
// a few words.
constexpr std::pair<const char*, const char*> kEstimators[] = {
    {"bulk_creep", "the bulk's creep alone, edge rates as boundary data"},
    {"whole_profile", "the whole profiles, buffers and walls included"},
    {"sinh_lengths", "sinh-fit lengths l(Y_b), the paper's method"}};

std::string estimator_without_value(const std::string& key) {
  if (key == "sinh_lengths")
    return "no value: every run's sinh length is left out (outside the linear window, degenerate or at "
           "yield; "
           "see the runs listed below)";
  if (key == "bulk_creep")
    return "no value: no run's bulk determines nu (fit failed, or its error exceeds nu)";
  return "no value: the whole-profile fit did not converge (calibration.json nu_nonlinear.message)";
}

// One sentence on the mu(I) fit of a group: how many runs, over which I, how good.
std::string law_provenance(const GroupReport& g) {
  const auto& cal = g.calibration;
  double I_lo = INFINITY, I_hi = 0;
  int n = 0;
  for (const auto& p : cal.at("profiles"))
    if (p.value("in_mu_fit", false))
      ++n, I_lo = std::min(I_lo, num(p, "I")), I_hi = std::max(I_hi, num(p, "I"));
  const auto& f = cal.at("mu_fit");
  const int dof = f.value("dof", 0);
  return fmt::format("{}: {} {}runs, I = {:.2g} … {:.2g}{}", g.group->name, n,
                     g.group->mu_only ? "uniform-shear " : "", I_lo, I_hi,
                     dof > 0 ? fmt::format(", chi2/dof = {:.2g}", num(f, "chi2") / dof) : std::string());
}

// (1) The calibration against the paper: one table per calibrated group that is not only the
// source of another group's mu(I).
void result_section(std::ostringstream& md, const ReportInput& in) {
  std::set<std::string> law_sources;
  for (const auto& g : in.groups)
    if (!g.group->rheology_from.empty()) law_sources.insert(g.group->rheology_from);
  md << "## Result against the paper\n\n";
  bool any = false;
  for (const auto& g : in.groups) {
    if (!g.group->calibrate || law_sources.count(g.group->name)) continue;
    any = true;
    if (!g.calibrated) {
      md << fmt::format("**{}**: no calibration: {}\n\n", g.group->name, g.calibration_error);
      continue;
    }
    const calibration::CalibrationSummary& sum = g.summary;
    const ReferenceValues* paper = g.group->paper ? &*g.group->paper : nullptr;
    const GroupReport* law_group =
        g.group->rheology_from.empty() ? &g : find_group(in, g.group->rheology_from);
    md << fmt::format(
        "**{}**\n\n| parameter | this campaign | paper | difference | from |\n| --- | --- | --- | --- | --- "
        "|\n",
        g.group->name);
    auto law_row = [&](const char* key, const calibration::LawParameter& p, double ref) {
      std::string v = pm(p.value, p.error);
      if (p.fixed.value_or(false)) v += " (fixed)";
      md << fmt::format("| {} | {} | {} | {} | {} |\n", key, v, paper ? fmt::format("{:.4g}", ref) : "–",
                        paper ? difference(p.value, p.error, ref) : "–",
                        law_group && law_group->calibrated ? law_provenance(*law_group) : "–");
    };
    law_row("mu_c", sum.mu_c, paper ? paper->mu_c : 0);
    law_row("b", sum.b, paper ? paper->b : 0);
    law_row("alpha", sum.alpha, paper ? paper->alpha : 0);
    const std::string paper_nu = !paper ? "–" : pm(paper->nu, paper->nu_error);
    if (!sum.nu_estimates.empty()) {
      // The headline first (rheology.toml's nu, with its error terms), the others as diagnostics.
      auto row = [&](const calibration::EstimatorValue& e, const char* what, bool headline) {
        const bool none = !std::isfinite(e.estimate.value);
        const std::string label = headline ? fmt::format("**nu** (headline: {})", e.name)
                                           : fmt::format("nu [{}], diagnostic", e.name);
        std::string v = none ? estimator_without_value(e.name) : pm(e.estimate.value, e.estimate.error);
        if (headline && !none) v = "**" + v + "** (" + calibration::error_terms_text(e.terms) + ")";
        md << fmt::format(
            "| {} | {} | {} | {} | {}: {} of {} runs; {} |\n", label, v, paper_nu,
            paper && !none ? difference(e.estimate.value, e.estimate.error, paper->nu, paper->nu_error) : "–",
            g.group->name, e.n_profiles, g.run_dirs.size(), what);
      };
      auto find = [&](const std::string& key) {
        return std::find_if(sum.nu_estimates.begin(), sum.nu_estimates.end(),
                            [&](const calibration::EstimatorValue& v) { return v.name == key; });
      };
      for (const bool headline : {true, false})
        for (const auto& [key, what] : kEstimators) {
          const auto e = find(key);
          if (e == sum.nu_estimates.end() || (key == sum.nu_estimator) != headline) continue;
          row(*e, what, headline);
        }
    } else {
      md << fmt::format("| nu | {} | {} | {} | {} |\n", pm(sum.nu.value, sum.nu.error), paper_nu,
                        paper ? difference(sum.nu.value, sum.nu.error, paper->nu) : "–", g.group->name);
    }
    md << "\n";
    if (!sum.nu_estimator.empty())
      md << fmt::format(
          "The calibrated nu (in `{}/calibration/rheology.toml` and the predictions) is the {} estimate "
          "({}). A good estimator gives the same nu in every run (nu_by_run.png).\n\n",
          g.group->name, sum.nu_estimator, sum.nu_why);
    if (law_group != &g && law_group && !law_group->group->note.empty())
      md << law_group->group->note << "\n\n";
    if (!g.group->note.empty()) md << g.group->note << "\n\n";
  }
  if (!any) md << "No group of this campaign is calibrated (studies only; tables below).\n\n";
}

// (2) The figures, those people look at first first.
void figures_section(std::ostringstream& md, const ReportInput& in, bool plots) {
  if (!plots) return;
  std::ostringstream f;
  for (const auto& g : in.groups) {
    if (!g.calibrated) continue;
    const std::string c = g.group->name + "/calibration";
    f << fmt::format(
        "![{0}: {2}]({1}/mu_I.png)\n", g.group->name, c,
        g.group->rheology_from.empty() ? "mu(I)" : "its runs against the mu(I) of " + g.group->rheology_from);
    if (g.group->mu_only) continue;
    f << fmt::format("![{0}: nu per run and estimator]({1}/nu_by_run.png)\n", g.group->name, c);
    if (!g.predictions.empty())
      f << fmt::format("![{0}: DEM and calibrated continuum]({0}/predictions/predictions.png)\n",
                       g.group->name);
    f << fmt::format("![{0}: l(Y_b)]({1}/ell_Y.png)\n![{0}: sinh fits]({1}/profiles.png)\n", g.group->name,
                     c);
  }
  if (!f.str().empty()) md << "## Figures\n\n" << f.str() << "\n";
}

// Why one run of a calibrated group has no value from a fit, in words; empty: nothing failed.
std::vector<std::string> run_problems(const json& cal, const json& profile, const json& prediction) {
  std::vector<std::string> why;
  const std::string name = run_name(profile.value("source", ""));
  if (has_flag(profile, "fit_failed")) why.push_back("its sinh fit did not converge");
  else if (has_flag(profile, "degenerate"))
    why.push_back(
        fmt::format("its sinh fit is degenerate (l = {:.3g} d: longer than H/2 or shorter than a bin, so "
                    "l and gamma_dot_inf cannot be told apart)",
                    num(profile, "ell")));
  if (has_flag(profile, "linear_bulk"))
    why.push_back("its bulk is linear within the errors, so I is the bulk slope's");
  if (has_flag(profile, "nonlinear") && !has_flag(profile, "degenerate") && !has_flag(profile, "fit_failed"))
    why.push_back(fmt::format(
        "it is outside the linear window (measure {:.2g} > {:.2g}: the buffers drive the bulk "
        "beyond linear response, so its sinh length is not l_< or l_>)",
        num(profile, "linear_window"), num(cal.value("options", json::object()), "linear_window_max")));
  if (has_flag(profile, "at_yield")) why.push_back("its Y_b is at 1, where l diverges");
  if (cal.contains("nu_estimates"))
    for (const auto& [key, what] : kEstimators) {
      if (!cal.at("nu_estimates").contains(key) || std::string(key) == "sinh_lengths") continue;
      for (const auto& r : cal.at("nu_estimates").at(key).value("per_run", json::array()))
        if (run_name(r.value("run", "")) == name && !r.value("used", true))
          why.push_back(fmt::format("{} left it out ({})", key,
                                    r.value("converged", true)
                                        ? "its nu error exceeds nu"
                                        : r.value("message", std::string("did not converge"))));
    }
  if (prediction.is_object() && prediction.value("status", "") != "flowing")
    why.push_back(fmt::format("the continuum prediction is {}", prediction.value("status", "failed")));
  return why;
}

std::map<std::string, json> predictions_by_run(const GroupReport& g) {
  std::map<std::string, json> pred;
  for (const auto& p : g.predictions) pred[p.value("run", "")] = p;
  return pred;
}

// (3) Every run with a failed or left-out fit, once, with the reasons; then remarks that hold
// for several runs (a creep floor below yield).
void problems_section(std::ostringstream& md, const ReportInput& in) {
  std::ostringstream list;
  std::ostringstream remarks;
  for (const auto& g : in.groups) {
    if (!g.calibrated || g.group->mu_only) continue;  // uniform shear has no relaxation to fit
    const auto pred = predictions_by_run(g);
    int creep = 0, below = 0;
    for (const auto& p : g.calibration.at("profiles")) {
      const std::string name = run_name(p.value("source", ""));
      const auto it = pred.find(name);
      const auto why = run_problems(g.calibration, p, it == pred.end() ? json() : it->second);
      if (!why.empty()) {
        list << fmt::format("- {}/{}: ", g.group->name, name);
        for (std::size_t k = 0; k < why.size(); ++k) list << (k ? "; " : "") << why[k];
        list << ".\n";
      }
      below += num(p, "Y_b") < 1;
      creep += has_flag(p, "gamma_dot_inf_below_yield");
    }
    if (creep > 0)
      remarks << fmt::format(
          "- {}: in {} of {} runs below yield the sinh fit finds a bulk rate gamma_dot_inf more than "
          "3 errors above 0, which the theory forbids below yield: the bulk creeps on a floor, and "
          "the sinh form reads the edge layer as l. bulk_creep fits that bulk with I_b = 0.\n",
          g.group->name, creep, below);
  }
  if (list.str().empty() && remarks.str().empty()) return;
  md << "## Runs whose fits failed or were left out\n\n";
  md << (list.str().empty() ? std::string("None.\n") : list.str());
  if (!remarks.str().empty()) md << "\nRemarks:\n\n" << remarks.str();
  md << "\n";
}

// (4) Per-run detail of a calibrated group.
void calibrated_detail(std::ostringstream& md, const GroupReport& g) {
  const auto& cal = g.calibration;
  if (g.group->mu_only) {
    md << "Uniform shear: mu = tau/P_b, I from the bulk (the sinh fit's gamma_dot_inf, or the bulk slope "
          "where the "
          "bulk is linear: no relaxation is expected without buffers).\n\n"
          "| run | I | mu | I from | in the mu(I) fit |\n| --- | --- | --- | --- | --- |\n";
    for (const auto& p : cal.at("profiles"))
      md << fmt::format("| {} | {} | {} | {} | {} |\n", run_name(p.value("source", "")),
                        pm(num(p, "I"), num(p, "I_err")), pm(num(p, "mu"), num(p, "mu_err")),
                        p.value("linear_bulk", false) ? "bulk slope" : "sinh fit",
                        p.value("in_mu_fit", false) ? "yes" : "no");
    return;
  }
  // nu of each estimator per run, keyed by run name.
  std::map<std::string, std::map<std::string, std::string>> nu_of;
  if (cal.contains("nu_estimates"))
    for (const auto& [key, e] : cal.at("nu_estimates").items())
      for (const auto& r : e.value("per_run", json::array()))
        nu_of[run_name(r.value("run", ""))][key] =
            pm(num(r, "nu"), num(r, "nu_err")) + (r.value("used", true) ? "" : " (left out)");
  const auto pred = predictions_by_run(g);
  const double mu_c = g.summary.mu_c.value;
  const Rheology law = g.summary.rheology();
  auto model_length = [&](double Y) {  // l_< below, l_> above yield of the calibrated law
    const double l = std::isfinite(Y) && std::isfinite(law.nu) ? relaxation_length(law, Y) : NAN;
    return std::isfinite(l) ? fmt::format("{:.3g}", l) : std::string("–");
  };
  md << "Y_b = tau/(mu_c P_b) with the calibrated mu_c; I and l from the paper's sinh fit of the bulk "
        "(\"–\": the fit "
        "gives no length, see above); l model = l_< or l_> of the calibrated law; nu per run from each "
        "estimator; "
        "the prediction compares u over the bins of the non-local fit.\n\n"
        "| run | Y_b | P_b | tau | I | l sinh [d] | l model [d] | nu sinh_lengths | nu bulk_creep | nu "
        "whole_profile | "
        "prediction rms(u) / chi2 per point |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
        "--- |\n";
  for (const auto& p : cal.at("profiles")) {
    const std::string name = run_name(p.value("source", ""));
    const double Y_b = num(p, "mu") / mu_c;
    const bool no_length = has_flag(p, "fit_failed") || has_flag(p, "degenerate");
    std::string prediction = "–";
    if (const auto it = pred.find(name); it != pred.end())
      prediction =
          it->second.value("status", "") == "flowing"
              ? fmt::format("{:.3g} / {:.3g}", num(it->second, "rms_u"), num(it->second, "chi2_per_point"))
              : it->second.value("status", "failed");
    auto nu_cell = [&](const char* k) {
      const auto r = nu_of.find(name);
      return r != nu_of.end() && r->second.count(k) ? r->second.at(k) : std::string("–");
    };
    md << fmt::format("| {} | {:.3f} | {:.3f} | {:.4f} | {} | {} | {} | {} | {} | {} | {} |\n", name, Y_b,
                      num(p, "P_b"), num(p, "tau"), pm(num(p, "I"), num(p, "I_err")),
                      no_length ? "–" : pm(num(p, "ell"), num(p, "ell_err")), model_length(Y_b),
                      nu_cell("sinh_lengths"), nu_cell("bulk_creep"), nu_cell("whole_profile"), prediction);
  }
  if (cal.contains("divergence")) {
    md << "\n";
    // The paper's divergence l ~ |Y_b - 1|^(-1/2), on the sinh-fit lengths of each side.
    for (const char* side : {"below", "above", "below_all_resolved", "above_all_resolved"}) {
      if (!cal.at("divergence").contains(side)) continue;
      const auto& d = cal.at("divergence").at(side);
      const std::size_t n = d.value("points", std::size_t{0});
      const std::string s(side);
      md << fmt::format("- l ~ |Y_b - 1|^p {} yield{}: {}\n", s.substr(0, 5),
                        s.size() > 5 ? " (every resolved length, nonlinear ones included)" : "",
                        n < 2
                            ? fmt::format("not determined ({} usable sinh length{})", n, n == 1 ? "" : "s")
                            : fmt::format("p = {} from {} points (paper: -1/2)",
                                          d.at("exponent_error").is_number()
                                              ? pm(num(d, "exponent"), num(d, "exponent_error"))
                                              : fmt::format("{:.3g} (two points, exact)", num(d, "exponent")),
                                          n));
    }
  }
  if (cal.contains("window_scan") && !cal.at("window_scan").empty()) {
    md << fmt::format(
        "\nThe whole-profile fit repeated with other comparison windows (u compared farther than w from "
        "the walls; the calibration uses w = {:g} d). Values that move with w mean the model does not "
        "describe the profiles near the walls:\n\n",
        cal.at("options").value("wall_exclusion", 1.0));
    md << "| w [d] | mu_c | b | alpha | nu | chi2 / dof |\n| --- | --- | --- | --- | --- | --- |\n";
    for (const auto& r : cal.at("window_scan")) {
      auto cell = [&](const char* k) {
        return r.contains(k) ? pm(num(r.at(k), "value"), num(r.at(k), "error")) : std::string("(held)");
      };
      md << fmt::format("| {:g} | {} | {} | {} | {} | {:.0f} / {}{} |\n", num(r, "wall_exclusion"),
                        cell("mu_c"), cell("b"), cell("alpha"), cell("nu"), num(r, "chi2"), r.value("dof", 0),
                        r.value("converged", false) ? "" : " (not converged)");
    }
  }
}

void study_detail(std::ostringstream& md, const GroupReport& g) {
  if (incline_study_detail(md, g.study)) return;
  md << "Uniform shear, mu = tau/P at the walls, I = bulk shear rate d / sqrt(P/rho) (block errors); "
        "cost = CPU seconds of the stepping loop.\n\n"
     << "| run | k_n/P | mu_p | I | mu | dt | steps | cost [s] |\n| --- | --- | --- | --- | --- | --- | --- "
        "| --- |\n";
  for (const auto& r : g.study)
    md << fmt::format("| {} | {:g} | {:g} | {} | {} | {:.3g} | {} | {:.3g} |\n", r.value("run", ""),
                      num(r, "kn_over_P"), num(r, "mu_p"), pm(num(r, "I"), num(r, "I_err")),
                      pm(num(r, "mu"), num(r, "mu_err")), num(r, "dt"), r.value("steps", 0ULL),
                      num(r, "stepping_seconds"));
}

json group_json(const GroupReport& g) {
  json gj = {{"name", g.group->name},
             {"scene", g.group->scene},
             {"calibrate", g.group->calibrate},
             {"mu_only", g.group->mu_only},
             {"rheology_from", g.group->rheology_from}};
  json runs = json::array();
  for (const auto& d : g.run_dirs) runs.push_back(d.string());
  gj["runs"] = runs;
  if (g.group->paper) {
    const auto& p = *g.group->paper;
    gj["paper"] = {{"mu_c", p.mu_c}, {"b", p.b}, {"alpha", p.alpha}, {"nu", p.nu}, {"nu_error", p.nu_error}};
  }
  if (!g.group->calibrate) {
    gj["study"] = g.study;
    return gj;
  }
  if (!g.calibrated) {
    gj["calibration_error"] = g.calibration_error;
    return gj;
  }
  json v = g.summary.to_json();  // the headline; the fits' detail as calibration.json has it
  for (const char* k : {"nu_linear", "nu_nonlinear", "mu_fit"})
    if (g.calibration.contains(k)) v[k] = g.calibration.at(k);
  gj["calibration"] = v;
  gj["calibration_file"] = (fs::path(g.group->name) / "calibration" / "calibration.json").string();
  gj["predictions"] = g.predictions;
  if (!g.joint.is_null())
    gj["joint_fit_file"] = (fs::path(g.group->name) / "calibration" / "joint_fit.json").string();
  return gj;
}

}  // namespace

json write_report(const ReportInput& in) {
  const Campaign& c = *in.campaign;
  std::ostringstream md;
  md << "# nlrheo pipeline report\n\n";
  if (!c.title.empty()) md << c.title << "\n\n";
  md << fmt::format(
      "Campaign `{}`, program nlrheo {} ({}), written {}, {} hardware threads. Units d = rho = 1, "
      "stresses in P_w, time in d sqrt(rho/P_w).\n\n",
      c.source_name, kVersion, kGitRevision, utc_now(), std::thread::hardware_concurrency());
  result_section(md, in);
  model_comparison_section(md, in);   // only for groups with model = "both"
  joint_calibration_section(md, in);  // only for groups with joint_* keys
  figures_section(md, in, in.plots);
  problems_section(md, in);
  md << "## Per-run detail\n\n";
  json j;
  j["program"] = {{"name", "nlrheo pipeline"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["campaign"] = {{"source", c.source_name}, {"title", c.title}};
  j["written"] = utc_now();
  j["groups"] = json::array();
  for (const auto& g : in.groups) {
    md << "### " << g.group->name << "\n\n";
    if (!g.group->calibrate) study_detail(md, g);
    else if (g.calibrated) calibrated_detail(md, g);
    else md << "No calibration: " << g.calibration_error << "\n";
    md << "\n";
    j["groups"].push_back(group_json(g));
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
