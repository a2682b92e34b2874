// Pipeline stage 4: each DEM profile of a calibrated group predicted by the continuum model
// with the calibrated rheology, in the run's own measured P(z) and tau (ProfileModel,
// include/nlrheo/estimators/profile_model.hpp). Nothing is fitted here: the prediction uses the
// group's calibration only, so its deviation from the DEM is the test of the calibrated model.
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "nlrheo/estimators/profile_model.hpp"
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

}  // namespace

nlohmann::json predict_group(const CampaignGroup& g, const std::vector<calibration::ProfileData>& profiles,
                             const calibration::CalibrationSummary& calibration, const fs::path& out,
                             bool plot, std::vector<std::string>& warnings) {
  const Rheology rheology = calibration.rheology();
  // NGF's A by the estimator that gave the gradient law's nu: both models calibrated alike.
  const std::optional<Rheology> ngf = calibration.ngf_rheology(calibration.nu_estimator);
  const std::string ngf_estimator =
      calibration.ngf ? calibration.ngf->A_by(calibration.nu_estimator).name : "";
  const fs::path dir = out / g.name / "predictions";
  io::ensure_directory(dir);
  nlohmann::json rows = nlohmann::json::array();
  nlohmann::json plot_data = nlohmann::json::array();
  for (const auto& p : profiles) {
    const std::string run = fs::path(p.source).filename().string();
    ProfileModelOptions mo;
    mo.wall_exclusion = g.wall_exclusion;  // the same bins as the calibration compared
    const ProfilePrediction m = predict_profile(rheology, p, mo);
    nlohmann::json row = {{"run", run},
                          {"status", to_string(m.status)},
                          {"pressure", m.pressure},
                          {"Y_b", m.Y_b},
                          {"tau", m.tau},
                          {"points", m.points},
                          {"grid_points", m.grid_points}};
    if (m.status != FlowStatus::Flowing) {
      row["message"] = m.message;
      warnings.push_back(fmt::format("{}/{}: no continuum prediction ({}: {})", g.name, run,
                                     to_string(m.status), m.message));
      rows.push_back(row);
      continue;
    }
    // Deviation over the compared bins: rms of u_model - u_dem and chi2 per point (u_err).
    double sq = 0, wall_model = 0, wall_dem = 0;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (m.used[k]) sq += (m.u_at_data[k] - p.u[k]) * (m.u_at_data[k] - p.u[k]);
    row["rms_u"] = m.points > 0 ? std::sqrt(sq / m.points) : std::nan("");
    row["chi2_per_point"] = m.points > 0 ? m.chi2 / m.points : std::nan("");
    row["weighted"] = m.weighted;
    // Velocity difference across the compared window: model against DEM.
    std::size_t lo = p.z.size(), hi = 0;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (m.used[k]) lo = std::min(lo, k), hi = k;
    if (lo < hi) {
      wall_model = m.u_at_data[hi] - m.u_at_data[lo];
      wall_dem = p.u[hi] - p.u[lo];
      row["delta_u_model"] = wall_model;
      row["delta_u_dem"] = wall_dem;
    }
    io::CsvTable t;
    t.add("z", p.z);
    t.add("u_dem", p.u);
    if (!p.u_err.empty()) t.add("u_dem_err", p.u_err);
    t.add("u_model", m.u_at_data);
    std::vector<double> used(m.used.begin(), m.used.end());
    t.add("compared", used);
    if (ngf) {
      // The same profile, bins and offset elimination with the calibrated NGF (issue 17).
      const ProfilePrediction mn = predict_profile(*ngf, p, mo);
      row["gradient"] = misfit(p, m);
      row["ngf"] = misfit(p, mn);
      row["ngf"]["Y"] = mn.Y_b;  // tau/(mu_s P_b)
      t.add("u_model_ngf",
            mn.status == FlowStatus::Flowing ? mn.u_at_data : std::vector<double>(p.z.size(), std::nan("")));
    }
    io::write_file_atomic(
        dir / (run + ".csv"),
        t.to_text(
            fmt::format("nlrheo pipeline: DEM profile {} and the continuum prediction with the "
                        "calibrated rheology (mu_c = {:.5g}, b = {:.5g}, alpha = {:.5g}, nu = {:.5g}); "
                        "model velocity offset {:.4g} eliminated; units d = rho = 1",
                        p.source, calibration.mu_c.value, calibration.b.value, calibration.alpha.value,
                        rheology.nu, m.offset) +
            (ngf ? fmt::format(
                       "; u_model_ngf: the calibrated NGF (A = {:.5g} by {}, mu_s = {:.5g}, b = {:.5g})",
                       ngf->ngf.A, ngf_estimator, ngf->ngf.mu_s, ngf->ngf.b)
                 : std::string())));
    rows.push_back(row);
    plot_data.push_back({{"run", run},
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

}  // namespace nlrheo::pipeline
