// The pipeline's incline groups: study rows, the stopping angle of each thickness, and the
// calibrated laws' h_stop(theta) (nlrheo/pipeline/predict_incline.hpp).
#include "nlrheo/pipeline/predict_incline.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "nlrheo/calibration/calibration_summary.hpp"
#include "nlrheo/calibration/threshold_fit.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/pipeline/mu_c_report.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo::pipeline {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double num(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : kNaN;
}

nlohmann::json read_json_file(const std::filesystem::path& p) {
  std::ifstream f(p);
  if (!f) throw InputError(fmt::format("{}: cannot open", p.string()));
  try {
    return nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: not readable JSON ({})", p.string(), e.what()));
  }
}

// The stopping angle of the continuum incline for a layer of thickness h (docs/physics.md#incline-threshold):
// it flows when nu (pi/(2h))^2 + 1 - tan(theta)/mu_c < 0, i.e. above
// theta_stop(h) = atan(mu_c (1 + nu pi^2 / (4 h^2))). NGF's (docs/physics.md#ngf-incline-threshold)
// is the same with mu_c = mu_s and nu = A^2/mu_s, the mapping every NGF law below carries.
double model_theta_stop(double mu_c, double nu, double h) {
  return std::atan(mu_c * (1 + nu * kPi * kPi / (4 * h * h))) / kDeg;
}
// ... and the thickness below which a layer at theta stops (infinite at or below atan(mu_c)).
double model_h_stop(double mu_c, double nu, double theta_deg) {
  const double y = std::tan(theta_deg * kDeg) / mu_c;
  return y > 1 ? 0.5 * kPi * std::sqrt(nu / (y - 1)) : std::numeric_limits<double>::infinity();
}

// A label for a calibration file: the folder that holds its calibration/ folder (the group).
std::string label_of(const std::filesystem::path& f) {
  const auto parent = f.parent_path();
  if (parent.filename() == "calibration" && !parent.parent_path().filename().empty())
    return parent.parent_path().filename().string();
  return f.stem().string();
}

std::string pm(double v, double e, int digits = 3) {
  if (!std::isfinite(v)) return "–";
  if (!std::isfinite(e)) return fmt::format("{:.{}g}", v, digits);
  return fmt::format("{:.{}g} ± {:.2g}", v, digits, e);
}

// One calibrated law: mu(I) = mu_c + b I^alpha and a nu (an estimator's, or 0: local), or NGF
// (mu_s = mu_c, b, alpha = 1, an estimator's A; nu = A^2/mu_s, the incline-threshold mapping).
struct Law {
  std::string calibration, estimator;
  double mu_c, b, alpha, nu;
  bool ngf = false;
  double A = kNaN;
};

std::vector<Law> laws_of(const std::vector<std::pair<std::string, nlohmann::json>>& calibrations) {
  std::vector<Law> out;
  for (const auto& [label, cal] : calibrations) {
    const auto s = calibration::CalibrationSummary::from_json(cal);
    const double mu_c = s.mu_c.value, b = s.b.value, alpha = s.alpha.value;
    for (const auto& e : s.nu_estimates)
      if (std::isfinite(e.estimate.value)) out.push_back({label, e.name, mu_c, b, alpha, e.estimate.value});
    out.push_back({label, "local (nu = 0)", mu_c, b, alpha, 0.0});
  }
  // NGF beside them (issue 30 item 5): one law per estimator of A in calibration.json ngf.
  for (const auto& [label, cal] : calibrations) {
    if (!cal.contains("ngf") || !cal["ngf"].is_object()) continue;
    const auto& g = cal["ngf"];
    const double mu_s = num(g.value("mu_s", nlohmann::json()), "value");
    const double b = num(g.value("b", nlohmann::json()), "value");
    if (!std::isfinite(mu_s) || !std::isfinite(b)) continue;
    const nlohmann::json estimates = g.value("A_estimates", nlohmann::json::object());
    for (const auto& [name, e] : estimates.items()) {
      const double A = num(e, "value");
      if (std::isfinite(A) && A > 0) out.push_back({label, name, mu_s, b, 1.0, A * A / mu_s, true, A});
    }
  }
  return out;
}

nlohmann::json law_json(const Law& L) {
  nlohmann::json j = {{"calibration", L.calibration},
                      {"estimator", L.estimator},
                      {"model", L.ngf ? "ngf" : "gradient"},
                      {"mu_c", L.mu_c},
                      {"nu", L.nu}};
  if (L.ngf) j["mu_s"] = L.mu_c, j["A"] = L.A;
  return j;
}

// The continuum incline of docs/scenes.md#incline with the law: u(z) on its grid.
// NGF: g = 0 at the base (the incline's default, docs/scenes.md#incline), dg/dz = 0 at the surface.
Solution1D solve_incline(const Law& law, double h, double theta, double phi) {
  const std::string rheology =
      law.ngf
          ? fmt::format("model = \"ngf\"\nmu_s = {:.17g}\nb = {:.17g}\nA = {:.17g}\n", law.mu_c, law.b, law.A)
          : fmt::format("law = \"power\"\nmu_c = {:.17g}\nb = {:.17g}\nalpha = {:.17g}\nnu = {:.17g}\n",
                        law.mu_c, law.b, law.alpha, law.nu);
  const std::string base = law.ngf ? "" : "[boundary.bottom]\ntype = \"dirichlet\"\nI = 0.0\n";
  const std::string text = fmt::format(
      "[scene]\ngeometry = \"incline\"\n[rheology]\n{}[incline]\nh = {:.17g}\ntheta = {:.17g}\nphi = "
      "{:.17g}\n"
      "{}[boundary.top]\ntype = \"neumann\"\n[grid]\nn = 801\n[solver]\nscheme = \"second_order\"\n",
      rheology, h, theta, phi, base);
  ParamReader reader = ParamReader::from_string(text, "incline prediction");
  const Scene scene = read_scene(reader);
  reader.finish();
  return solve_scene(scene);
}

double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (x.empty()) return kNaN;
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), at);
  const std::size_t k = static_cast<std::size_t>(it - x.begin());
  const double t = (at - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

const std::vector<double>& csv_column(const io::CsvTable& t, const std::string& name) {
  for (std::size_t k = 0; k < t.names.size(); ++k)
    if (t.names[k] == name) return t.columns[k];
  throw InputError(fmt::format("profiles.csv: no column {}", name));
}
// The stopping-angle estimator's section (docs/nu_estimators.md#stopping-angle).
void threshold_fit_detail(std::ostringstream& md, const nlohmann::json& fit) {
  if (fit.contains("error")) {
    md << "\nStopping-angle fit: not possible (" << fit.at("error").get<std::string>() << ").\n";
    return;
  }
  md << fmt::format(
      "\nStopping-angle fit (threshold_fit.json): each model's threshold law fitted to the brackets by the "
      "likelihood of interval-censored data, a Gaussian scatter sigma = {:g} deg of each layer's stopping "
      "angle about the law; errors from the Hessian, profile-likelihood interval beside; deviance against "
      "a law through every bracket's middle (a chi2 with n - 2 dof):\n\n"
      "| model | parameter 1 | parameter 2 | correlation | profile intervals | deviance / dof | inside "
      "brackets "
      "| theta_stop at the brackets' h [deg] |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
      num(fit, "sigma_deg"));
  const std::pair<const char*, std::array<const char*, 2>> models[] = {{"gradient", {"mu_c", "nu"}},
                                                                       {"ngf", {"mu_s", "A"}}};
  for (const auto& [key, names] : models) {
    if (!fit.contains(key)) continue;
    const auto& m = fit.at(key);
    std::string cells[2], intervals;
    for (int i = 0; i < 2; ++i) {
      const auto& p = m.at(names[i]);
      cells[i] = fmt::format("{} = {}", names[i], pm(num(p, "value"), num(p, "error"), 4));
      const auto& iv = p.at("profile_interval");
      intervals += fmt::format("{}{} [{}, {}]", i ? "; " : "", names[i],
                               iv[0].is_number() ? fmt::format("{:.4g}", iv[0].get<double>()) : "–",
                               iv[1].is_number() ? fmt::format("{:.4g}", iv[1].get<double>()) : "–");
    }
    std::string th;
    for (const auto& t : m.at("theta_stop_model"))
      th += fmt::format("{}{:.2f}", th.empty() ? "" : ", ", t.get<double>());
    md << fmt::format("| {} | {} | {} | {:.3f} | {} | {:.3g} / {} | {}/{} | {} |\n", key, cells[0], cells[1],
                      num(m, "correlation"), intervals, num(m, "deviance"), m.value("dof", 0),
                      m.value("inside_brackets", 0), fit.at("brackets").size(), th);
  }
}
}  // namespace

nlohmann::json incline_study_row(const std::string& run_name, const nlohmann::json& j) {
  const auto& in = j.at("incline");
  const auto& perf = j.at("performance");
  return {{"run", run_name},
          {"theta", in.at("theta")},
          {"theta_start", in.at("theta_start")},
          {"h_nominal", in.at("h_nominal")},
          {"surface_height", in.at("surface_height")},
          {"mass_thickness", in.at("mass_thickness")},
          {"phi_bulk", in.at("phi_bulk")},
          {"flowing", in.at("flowing")},
          {"flow_rate", in.at("flow_rate").at("mean")},
          {"flow_rate_err", in.at("flow_rate").at("stderr")},
          {"kinetic_energy", in.at("kinetic_energy_per_grain").at("mean")},
          {"kinetic_energy_last", in.at("kinetic_energy_per_grain").at("last")},
          {"stress_ratio", in.at("stress_ratio").at("mean")},
          {"stress_ratio_err", in.at("stress_ratio").at("stderr")},
          {"tan_theta", in.at("stress_ratio").at("tan_theta")},
          {"kn_over_P", j.at("scene").at("dem").at("kn_over_P")},
          {"mu_p", j.at("scene").at("dem").at("mu_p")},
          {"grains", j.at("grains").at("free")},
          {"dt", j.at("time_step").at("dt")},
          {"steps", j.at("steps").at("done")},
          {"stepping_seconds", perf.at("stepping_seconds_this_process")},
          {"particle_steps_per_second", perf.at("particle_steps_per_second")}};
}

nlohmann::json incline_stopping(const nlohmann::json& rows,
                                const std::vector<std::pair<std::string, nlohmann::json>>& calibrations) {
  // Per nominal thickness: the largest angle that stopped, the smallest above it that flowed.
  std::map<double, std::vector<const nlohmann::json*>> by_h;
  for (const auto& r : rows) by_h[r.at("h_nominal").get<double>()].push_back(&r);
  nlohmann::json brackets = nlohmann::json::array();
  for (const auto& [h, rs] : by_h) {
    double stopped = -1, flowing = 1e9, h_dep = kNaN;
    for (const auto* r : rs)
      if (!r->at("flowing").get<bool>() && r->at("theta").get<double>() > stopped) {
        stopped = r->at("theta").get<double>();
        h_dep = num(*r, "mass_thickness");  // the deposit's thickness, as h_stop is measured
      }
    bool monotonic = true;
    for (const auto* r : rs) {
      const double t = r->at("theta").get<double>();
      if (r->at("flowing").get<bool>()) {
        if (t > stopped) flowing = std::min(flowing, t);
        else monotonic = false;
      }
    }
    nlohmann::json b = {{"h_nominal", h}, {"runs", rs.size()}, {"monotonic", monotonic}};
    b["theta_stopped"] = stopped >= 0 ? nlohmann::json(stopped) : nlohmann::json(nullptr);
    b["theta_flowing"] = flowing < 1e9 ? nlohmann::json(flowing) : nlohmann::json(nullptr);
    b["h_deposit"] = std::isfinite(h_dep) ? nlohmann::json(h_dep) : nlohmann::json(nullptr);
    const bool bracketed = stopped >= 0 && flowing < 1e9;
    b["bracketed"] = bracketed;
    if (bracketed) {
      b["theta_stop"] = 0.5 * (stopped + flowing);
      b["theta_stop_halfwidth"] = 0.5 * (flowing - stopped);
    }
    brackets.push_back(b);
  }
  // The laws: one per estimator of nu of each calibration, and the local law (nu = 0, no
  // thickness dependence) of each mu_c as the reference a non-local law must beat.
  nlohmann::json laws = nlohmann::json::array();
  for (const Law& L : laws_of(calibrations)) {
    const double mu_c = L.mu_c, nu = L.nu;
    nlohmann::json law = law_json(L);
    nlohmann::json per_h = nlohmann::json::array();
    double sq = 0, signed_sum = 0;
    int n = 0, inside = 0;
    for (const auto& b : brackets) {
      const double h =
          b["h_deposit"].is_number() ? b["h_deposit"].get<double>() : b["h_nominal"].get<double>();
      const double th = model_theta_stop(mu_c, nu, h);
      nlohmann::json e = {{"h", h}, {"theta_stop_model", th}};
      if (b["bracketed"].get<bool>()) {
        const double mid = b["theta_stop"].get<double>(), hw = b["theta_stop_halfwidth"].get<double>();
        e["theta_stop_dem"] = mid;
        e["h_stop_model_at_dem_theta"] = model_h_stop(mu_c, nu, mid);
        e["inside_bracket"] = std::fabs(th - mid) <= hw;
        sq += (th - mid) * (th - mid);
        signed_sum += th - mid;
        inside += std::fabs(th - mid) <= hw ? 1 : 0;
        ++n;
      }
      per_h.push_back(e);
    }
    law["per_h"] = per_h;
    law["rms_theta_misfit_deg"] = n > 0 ? nlohmann::json(std::sqrt(sq / n)) : nlohmann::json(nullptr);
    law["mean_theta_misfit_deg"] = n > 0 ? nlohmann::json(signed_sum / n) : nlohmann::json(nullptr);
    law["inside_brackets"] = inside;
    law["brackets"] = n;
    laws.push_back(law);
  }
  return {{"brackets", brackets},
          {"laws", laws},
          {"note",
           "theta_stop(h): the continuum incline flows above atan(mu_c (1 + nu pi^2/(4 h^2))) "
           "(docs/physics.md#incline-threshold; NGF laws: mu_c = mu_s, nu = A^2/mu_s, "
           "docs/physics.md#ngf-incline-threshold), at h = the deposit's mass thickness (the "
           "stopped run at the bracket), else the nominal h; misfit = model - DEM bracket "
           "middle [degrees]"}};
}

nlohmann::json incline_velocity_predictions(
    const std::vector<std::pair<std::string, std::filesystem::path>>& runs, const nlohmann::json& rows,
    const std::vector<std::pair<std::string, nlohmann::json>>& calibrations,
    const std::filesystem::path& dir) {
  const std::vector<Law> laws = laws_of(calibrations);
  nlohmann::json out = nlohmann::json::array();
  if (laws.empty()) return out;
  io::ensure_directory(dir);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const nlohmann::json& row = rows.at(r);
    if (!row.at("flowing").get<bool>()) continue;
    const double h = row.at("mass_thickness").get<double>(), theta = row.at("theta").get<double>();
    const double phi = row.at("phi_bulk").get<double>();
    const io::CsvTable dem = io::read_csv(runs[r].second / "profiles.csv");
    const auto& z = csv_column(dem, "z");
    const auto& u = csv_column(dem, "u_x");
    const auto& ue = csv_column(dem, "u_x_err");
    io::CsvTable t;
    std::vector<double> zc, uc, uec;
    for (std::size_t k = 0; k < z.size(); ++k)
      if (z[k] <= h) {
        zc.push_back(z[k]);
        uc.push_back(u[k]);
        uec.push_back(ue[k]);
      }
    t.add("z", zc);
    t.add("u_dem", uc);
    t.add("u_dem_err", uec);
    // The DEM surface velocity: u at the last slab below h - 1 (the dilute top is noisy).
    double u_surf = kNaN;
    for (std::size_t k = 0; k < zc.size(); ++k)
      if (zc[k] <= h - 1) u_surf = uc[k];
    nlohmann::json per_law = nlohmann::json::array();
    for (std::size_t l = 0; l < laws.size(); ++l) {
      const Law& law = laws[l];
      const Solution1D sol = solve_incline(law, h, theta, phi);
      nlohmann::json e = law_json(law);
      e["status"] = to_string(sol.status);
      std::vector<double> um(zc.size(), 0.0);
      if (sol.status == FlowStatus::Flowing)
        for (std::size_t k = 0; k < zc.size(); ++k) um[k] = interpolate(sol.field.z, sol.u, zc[k]);
      // rms of u_model - u_dem over the slabs from 0.5 d above the base to 1 d below the surface.
      double sq = 0;
      int n = 0;
      for (std::size_t k = 0; k < zc.size(); ++k)
        if (zc[k] >= 0.5 && zc[k] <= h - 1 && std::isfinite(uc[k])) {
          sq += (um[k] - uc[k]) * (um[k] - uc[k]);
          ++n;
        }
      const double rms = n > 0 ? std::sqrt(sq / n) : kNaN;
      e["rms_u"] = rms;
      e["rms_u_over_surface"] = rms / u_surf;
      e["u_surface_model"] = interpolate(zc, um, h - 1);
      e["column"] = fmt::format("u_model_{}", l);
      e["law"] = {{"mu_c", law.mu_c}, {"b", law.b}, {"alpha", law.alpha}, {"nu", law.nu}};
      if (law.ngf) e["law"]["A"] = law.A;
      per_law.push_back(e);
      t.add(fmt::format("u_model_{}", l), um);
    }
    // What each column is goes into the study's JSON (the CSV starts with its header line,
    // docs/outputs.md): law l of "laws" is column u_model_l (0 where the incline is static).
    io::write_file_atomic(dir / (runs[r].first + ".csv"), t.to_text());
    out.push_back({{"run", runs[r].first},
                   {"theta", theta},
                   {"h", h},
                   {"phi", phi},
                   {"csv", runs[r].first + ".csv"},
                   {"u_surface_dem", u_surf},
                   {"laws", per_law}});
  }
  return out;
}

nlohmann::json incline_study(const CampaignGroup& g,
                             const std::vector<std::pair<std::string, std::filesystem::path>>& runs) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [name, dir] : runs)
    rows.push_back(incline_study_row(name, read_json_file(dir / "run.json")));
  std::vector<std::pair<std::string, nlohmann::json>> cals;
  for (const auto& f : g.predict_from) cals.emplace_back(label_of(f), read_json_file(f));
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& f : g.predict_from) sources.push_back(f.string());
  // The folder of the group's runs (out/<group>/<run>) holds predictions/.
  const std::filesystem::path group_dir =
      runs.empty() ? std::filesystem::path() : runs.front().second.parent_path();
  nlohmann::json stopping = incline_stopping(rows, cals);
  nlohmann::json fit = incline_threshold_fit(stopping.at("brackets"), g.threshold_sigma);
  fit["program"] = {{"version", kVersion}, {"git_revision", kGitRevision}};
  if (!group_dir.empty() && !fit.contains("error"))
    io::write_file_atomic(group_dir / "threshold_fit.json", io::to_json_text(fit));
  nlohmann::json study = {
      {"kind", "incline"},
      {"runs", rows},
      {"stopping", stopping},
      {"threshold_fit", fit},
      {"velocity", incline_velocity_predictions(runs, rows, cals, group_dir / "predictions")},
      {"predict_from", sources}};
  if (!g.mu_c_table.empty()) study["mu_c_table"] = incline_mu_c_table(g, fit, group_dir);
  return study;
}

nlohmann::json incline_threshold_fit(const nlohmann::json& stopping_brackets, double sigma_deg) {
  // Too few brackets is a result of the campaign (its angles did not bracket two thicknesses),
  // not a bad campaign: the study says so and the report goes on.
  try {
    return calibration::threshold_fit_json(calibration::brackets_from_stopping(stopping_brackets),
                                           {sigma_deg});
  } catch (const Error& e) {
    return {{"error", e.what()}};
  }
}

bool incline_study_detail(std::ostringstream& md, const nlohmann::json& study) {
  if (!study.is_object() || study.value("kind", "") != "incline") return false;
  md << "Layers down a rough incline: each run at `theta_start` for `t_start`, then at `theta`; "
        "flowing or stopped by its kinetic energy per grain (run.json's incline.stop_test). "
        "h = mass thickness; q = flow rate [sqrt(g d) d]; -sigma_xz/sigma_zz against tan theta in "
        "the bulk (block errors); cost = CPU seconds of the stepping loop.\n\n"
     << "| run | theta | h | state | q | -sigma_xz/sigma_zz | tan theta | steps | cost [s] |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : study.at("runs"))
    md << fmt::format("| {} | {:g} | {:.3g} | {} | {} | {} | {:.4f} | {} | {:.3g} |\n", r.value("run", ""),
                      num(r, "theta"), num(r, "mass_thickness"),
                      r.value("flowing", false) ? "flows" : "stopped",
                      pm(num(r, "flow_rate"), num(r, "flow_rate_err")),
                      pm(num(r, "stress_ratio"), num(r, "stress_ratio_err"), 4), num(r, "tan_theta"),
                      r.value("steps", 0ULL), num(r, "stepping_seconds"));
  const auto& st = study.at("stopping");
  md << "\nStopping angle per thickness (largest angle that stopped, smallest above it that flowed):\n\n"
     << "| h nominal | h deposit | stopped at | flows at | theta_stop |\n| --- | --- | --- | --- | --- |\n";
  for (const auto& b : st.at("brackets"))
    md << fmt::format(
        "| {:g} | {} | {} | {} | {} |\n", num(b, "h_nominal"), pm(num(b, "h_deposit"), kNaN),
        pm(num(b, "theta_stopped"), kNaN), pm(num(b, "theta_flowing"), kNaN),
        b.value("bracketed", false) ? pm(num(b, "theta_stop"), num(b, "theta_stop_halfwidth")) : "–");
  if (!st.at("laws").empty()) {
    md << "\nEach calibrated law's theta_stop(h) = atan(mu_c (1 + nu pi^2/(4 h^2))) against the DEM "
          "brackets (NGF: atan(mu_s + A^2 pi^2/(4 h^2)), the same curve with mu_c = mu_s, nu = A^2/mu_s; "
          "misfit = model - bracket middle, degrees):\n\n"
       << "| calibration | model | estimator | mu_c or mu_s | nu or A | rms misfit | mean misfit | inside "
          "brackets |\n"
       << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& l : st.at("laws"))
      md << fmt::format("| {} | {} | {} | {:.4g} | {:.3g} | {} | {} | {}/{} |\n", l.value("calibration", ""),
                        l.value("model", "gradient"), l.value("estimator", ""), num(l, "mu_c"),
                        l.value("model", "") == "ngf" ? num(l, "A") : num(l, "nu"),
                        pm(num(l, "rms_theta_misfit_deg"), kNaN), pm(num(l, "mean_theta_misfit_deg"), kNaN),
                        l.value("inside_brackets", 0), l.value("brackets", 0));
  }
  if (study.contains("threshold_fit")) threshold_fit_detail(md, study.at("threshold_fit"));
  if (study.contains("mu_c_table")) mu_c_table_detail(md, study.at("mu_c_table"));
  if (study.contains("velocity") && !study.at("velocity").empty()) {
    md << "\nVelocity profiles of the flowing runs against each law's continuum incline (same h, "
          "theta, phi; predictions/<run>.csv): rms of u_model - u_dem over [0.5, h - 1] d over the "
          "DEM surface velocity, and the model's surface velocity over the DEM's:\n\n"
       << "| run | theta | h | u_surface DEM |";
    const auto& first = study.at("velocity").front().at("laws");
    for (const auto& l : first)
      md << fmt::format(" {} {}{} |", l.value("calibration", ""), l.value("model", "") == "ngf" ? "NGF " : "",
                        l.value("estimator", ""));
    md << "\n| --- | --- | --- | --- |";
    for (std::size_t k = 0; k < first.size(); ++k) md << " --- |";
    md << "\n";
    for (const auto& v : study.at("velocity")) {
      const double us = num(v, "u_surface_dem");
      md << fmt::format("| {} | {:g} | {:.3g} | {:.3g} |", v.value("run", ""), num(v, "theta"), num(v, "h"),
                        us);
      for (const auto& l : v.at("laws")) {
        if (l.value("status", "") != "flowing") md << fmt::format(" {} |", l.value("status", ""));
        else
          md << fmt::format(" {:.2f} ({:.2f}) |", num(l, "rms_u_over_surface"),
                            num(l, "u_surface_model") / us);
      }
      md << "\n";
    }
  }
  md << "\n";
  return true;
}

}  // namespace nlrheo::pipeline
