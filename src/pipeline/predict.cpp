// The prediction step (include/nlrheo/pipeline/predict.hpp): each measured profile predicted by
// the continuum model with a given rheology, in the profile's own measured P(z) and tau
// (ProfileModel, include/nlrheo/estimators/profile_model.hpp). Nothing is fitted here: the
// prediction uses the law only, so its deviation from the data is the test of that law. The
// pipeline's stage 4 (predict_group) and `nlrheo predict` both run predict_profiles.
#include "nlrheo/pipeline/predict.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <variant>

#include <fmt/format.h>

#include "nlrheo/calibration/calibration_summary.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/pipeline/report.hpp"

namespace nlrheo::pipeline {

namespace fs = std::filesystem;

namespace {

// The misfit of one prediction: rms of u_model - u_dem and chi2 per point over the compared
// bins, and chi2 per point over the bins at the bulk edge (|z| > H/2 - 3 d: next to the buffers).
nlohmann::json misfit(const calibration::ProfileData& p, const ProfilePrediction& m) {
  if (m.status != FlowStatus::Flowing || m.points == 0)
    return {{"status", to_string(m.status)}, {"message", m.message}};
  double sq = 0, edge_chi2 = 0;
  int edge = 0;
  std::size_t j = 0;
  for (std::size_t k = 0; k < p.z.size(); ++k) {
    if (!m.used[k]) continue;
    sq += (m.u_at_data[k] - p.u[k]) * (m.u_at_data[k] - p.u[k]);
    if (std::fabs(p.z[k]) > p.H / 2 - 3 * p.d) edge_chi2 += m.residuals[j] * m.residuals[j], ++edge;
    ++j;
  }
  return {{"status", to_string(m.status)},
          {"rms_u", std::sqrt(sq / m.points)},
          {"chi2_per_point", m.chi2 / m.points},
          {"chi2_per_point_edge", edge > 0 ? nlohmann::json(edge_chi2 / edge) : nlohmann::json(nullptr)},
          {"points_edge", edge}};
}

std::vector<double> difference(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) d[k] = a[k] - b[k];
  return d;
}

nlohmann::json rheology_json(const Rheology& r) {
  if (r.is_ngf()) return {{"model", "ngf"}, {"A", r.ngf.A}, {"mu_s", r.ngf.mu_s}, {"b", r.ngf.b}};
  if (const auto* p = std::get_if<PowerLaw>(&r.law))
    return {{"model", "gradient"}, {"law", "power"},    {"mu_c", p->mu_c},
            {"b", p->b},           {"alpha", p->alpha}, {"nu", r.nu}};
  const auto& j = std::get<JopLaw>(r.law);
  return {{"model", "gradient"}, {"law", "jop"}, {"mu_s", j.mu_s},
          {"mu_2", j.mu_2},      {"I_0", j.I_0}, {"nu", r.nu}};
}

}  // namespace

std::string profile_label(const std::string& source, std::vector<std::string>& taken) {
  fs::path p(source);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();  // "runs/Yb0.8/" -> "Yb0.8"
  std::string n;
  if (fs::is_regular_file(p)) {
    n = p.stem().string();
    // `nlrheo solve` writes profile.csv in the folder that names the case.
    if (n == "profile" && !p.parent_path().filename().empty()) n = p.parent_path().filename().string();
  } else {
    n = p.filename().string();  // a run folder "Yb0.8" keeps its dot
  }
  for (char& ch : n)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-')) ch = '_';
  if (n.empty() || n == "." || n == "..") n = "profile";
  std::string unique = n;
  for (int k = 2; std::find(taken.begin(), taken.end(), unique) != taken.end(); ++k)
    unique = fmt::format("{}_{}", n, k);
  taken.push_back(unique);
  return unique;
}

nlohmann::json predict_profiles(const std::vector<calibration::ProfileData>& profiles,
                                const PredictionLaws& laws, const ProfileModelOptions& options,
                                const fs::path& dir, bool plot, const std::string& warning_prefix,
                                std::vector<std::string>& warnings) {
  // Every profile checked (ProfileModel's InputError) before the folder is made.
  std::vector<ProfileModel> models;
  for (const auto& p : profiles) models.emplace_back(p, options);
  io::ensure_directory(dir);
  std::vector<std::string> taken;
  nlohmann::json rows = nlohmann::json::array();
  nlohmann::json plot_data = nlohmann::json::array();
  for (auto& model : models) {
    const calibration::ProfileData& p = model.data();
    const std::string run = profile_label(p.source, taken);
    const ProfilePrediction m = model.predict(laws.law);
    nlohmann::json row = {{"run", run},
                          {"source", p.source},
                          {"status", to_string(m.status)},
                          {"pressure", m.pressure},
                          {"Y_b", m.Y_b},
                          {"tau", m.tau},
                          {"points", m.points},
                          {"grid_points", m.grid_points}};
    if (m.status != FlowStatus::Flowing) {
      row["message"] = m.message;
      warnings.push_back(fmt::format("{}{}: no continuum prediction ({}: {})", warning_prefix, run,
                                     to_string(m.status), m.message));
      rows.push_back(row);
      continue;
    }
    // Deviation over the compared bins: rms of u_model - u_dem and chi2 per point (u_err).
    double sq = 0;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (m.used[k]) sq += (m.u_at_data[k] - p.u[k]) * (m.u_at_data[k] - p.u[k]);
    row["rms_u"] = m.points > 0 ? std::sqrt(sq / m.points) : std::nan("");
    row["chi2_per_point"] = m.points > 0 ? m.chi2 / m.points : std::nan("");
    row["chi2_per_point_edge"] = misfit(p, m)["chi2_per_point_edge"];
    row["weighted"] = m.weighted;
    row["offset"] = m.offset;  // u_data ~ u_model + offset: the data's arbitrary velocity offset
    // Velocity difference across the compared window: model against DEM.
    std::size_t lo = p.z.size(), hi = 0;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (m.used[k]) lo = std::min(lo, k), hi = k;
    if (lo < hi) {
      row["delta_u_model"] = m.u_at_data[hi] - m.u_at_data[lo];
      row["delta_u_dem"] = p.u[hi] - p.u[lo];
    }
    io::CsvTable t;
    t.add("z", p.z);
    t.add("u_dem", p.u);
    if (!p.u_err.empty()) t.add("u_dem_err", p.u_err);
    t.add("u_model", m.u_at_data);
    t.add("residual", difference(m.u_at_data, p.u));
    std::vector<double> used(m.used.begin(), m.used.end());
    t.add("compared", used);
    if (laws.ngf) {
      // The same profile, bins and offset elimination with the calibrated NGF (issue 17).
      const ProfilePrediction mn = predict_profile(*laws.ngf, p, options);
      row["gradient"] = misfit(p, m);
      row["ngf"] = misfit(p, mn);
      row["ngf"]["Y"] = mn.Y_b;  // tau/(mu_s P_b)
      const std::vector<double> un =
          mn.status == FlowStatus::Flowing ? mn.u_at_data : std::vector<double>(p.z.size(), std::nan(""));
      t.add("u_model_ngf", un);
      t.add("residual_ngf", difference(un, p.u));
    }
    row["csv"] = run + ".csv";
    io::write_file_atomic(dir / (run + ".csv"), t.to_text());
    rows.push_back(row);
    plot_data.push_back({{"run", run},
                         {"data_label", p.format == "nlrheo_dem" ? "DEM"
                                        : p.format == "lammps"   ? "LAMMPS"
                                                                 : "data"},
                         {"Y_b", m.Y_b},
                         {"z", p.z},
                         {"u", p.u},
                         {"u_err", p.u_err},
                         {"z_model", m.z},
                         {"u_model", m.u},
                         {"I_model", m.I},
                         {"H", p.H},
                         {"Delta", p.Delta}});
  }
  if (plot && !plot_data.empty()) {
    io::write_file_atomic(dir / "predictions_data.json", io::to_json_text(plot_data));
    const auto r = io::run_plot(
        "predictions", {(dir / "predictions_data.json").string(), (dir / "predictions.png").string()});
    if (!r.ok) warnings.push_back(r.message);
  }
  return rows;
}

std::string misfit_csv(const nlohmann::json& rows, bool ngf) {
  auto num = [](const nlohmann::json& j, const char* key) {
    return j.contains(key) && j[key].is_number() && std::isfinite(j[key].get<double>())
               ? fmt::format("{:.17g}", j[key].get<double>())
               : std::string();
  };
  std::string out =
      "profile,status,Y_b,tau,points,rms_u,chi2_per_point,chi2_per_point_edge,delta_u_dem,delta_u_model";
  out += ngf ? ",rms_u_ngf,chi2_per_point_ngf\n" : "\n";
  for (const auto& r : rows) {
    out += fmt::format("{},{},{},{},{},{},{},{},{},{}", r["run"].get<std::string>(),
                       r["status"].get<std::string>(), num(r, "Y_b"), num(r, "tau"), num(r, "points"),
                       num(r, "rms_u"), num(r, "chi2_per_point"), num(r, "chi2_per_point_edge"),
                       num(r, "delta_u_dem"), num(r, "delta_u_model"));
    if (ngf) {
      const nlohmann::json n = r.contains("ngf") ? r["ngf"] : nlohmann::json::object();
      out += fmt::format(",{},{}", num(n, "rms_u"), num(n, "chi2_per_point"));
    }
    out += '\n';
  }
  return out;
}

PredictionLaws read_prediction_laws(const fs::path& file, nlohmann::json& description) {
  if (!fs::is_regular_file(file)) throw InputError(fmt::format("'{}': no such file", file.string()));
  description = {{"file", file.string()}};
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".json") {
    std::ifstream in(file);
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(ss.str());
    } catch (const nlohmann::json::exception& e) {
      throw InputError(fmt::format("'{}': not valid JSON ({})", file.string(), e.what()));
    }
    calibration::CalibrationSummary s;
    try {
      s = calibration::CalibrationSummary::from_json(j);
    } catch (const InputError& e) {
      throw InputError(fmt::format("'{}': {} (a calibration.json of nlrheo calibrate is expected)",
                                   file.string(), e.what()));
    }
    PredictionLaws laws{s.rheology(), s.ngf_rheology(s.nu_estimator)};
    if (!(laws.law.nu >= 0))
      throw InputError(
          fmt::format("'{}': nu = null: the calibration has no nu (--mu-only?); a prediction "
                      "needs the whole non-local law",
                      file.string()));
    description["kind"] = "calibration.json";
    // The bins the calibration compared: predict's default, so that it repeats the pipeline.
    if (j.contains("options") && j["options"].contains("wall_exclusion") &&
        j["options"]["wall_exclusion"].is_number())
      description["wall_exclusion"] = j["options"]["wall_exclusion"];
    description["nu_method"] = s.nu_method;
    description["law"] = rheology_json(laws.law);
    if (laws.ngf) {
      description["ngf"] = rheology_json(*laws.ngf);
      description["ngf"]["A_estimator"] = s.ngf->A_by(s.nu_estimator).name;
    }
    return laws;
  }
  // A TOML [rheology] table and nothing else: another table (a whole scene) is an unknown key.
  ParamReader r = ParamReader::from_file(file);
  PredictionLaws laws{read_rheology(r), std::nullopt};
  r.finish();
  description["kind"] = "rheology table";
  description["law"] = rheology_json(laws.law);
  return laws;
}

nlohmann::json predict_group(const CampaignGroup& g, const std::vector<calibration::ProfileData>& profiles,
                             const calibration::CalibrationSummary& calibration, const fs::path& out,
                             bool plot, std::vector<std::string>& warnings) {
  // NGF's A by the estimator that gave the gradient law's nu: both models calibrated alike.
  const PredictionLaws laws{calibration.rheology(), calibration.ngf_rheology(calibration.nu_estimator)};
  ProfileModelOptions mo;
  mo.wall_exclusion = g.wall_exclusion;  // the same bins as the calibration compared
  return predict_profiles(profiles, laws, mo, out / g.name / "predictions", plot, g.name + "/", warnings);
}

}  // namespace nlrheo::pipeline
