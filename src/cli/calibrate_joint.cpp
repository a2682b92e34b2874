// `nlrheo calibrate --joint` (calibrate_joint.hpp). The three data sets come from the files the
// other estimators write: the uniform-shear calibration's mu(I) points (the profiles it fitted,
// errors as its own fit weighted them), the buffered cell's runs read as `calibrate` reads them
// (bulk creep, the same windows and margin), and threshold_fit.json's brackets and sigma.
#include "calibrate_joint.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/estimators/joint_fit.hpp"
#include "nlrheo/estimators/joint_inputs.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::cli {
namespace {
using nlohmann::json;

void print(const std::string& key, const JointCalibration& c) {
  const auto& f = c.joint;
  std::string law;
  for (std::size_t j = 0; j < f.names.size(); ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    law += fmt::format("{}{} = {}", law.empty() ? "" : ", ", f.names[j],
                       f.held[j] ? fmt::format("{:.4g} (held)", f.value[i])
                                 : fmt::format("{:.4g} +- {:.2g}", f.value[i], f.error[i]));
  }
  std::cout << fmt::format("  {:<8} joint: {}{}\n", key, law, f.converged ? "" : " (" + f.message + ")");
  for (const auto& s : f.sets)
    if (s.present)
      std::cout << fmt::format("           {:<13} chi2 {:.4g} on {} points{}\n", joint_set_name(s.set),
                               s.chi2, s.points,
                               s.inside >= 0 ? fmt::format(", {}/{} brackets hit", s.inside, s.points) : "");
  for (const auto& r : c.leave_one_out)
    std::cout << fmt::format(
        "           without {:<13}: its chi2 {:.4g} on {} points (alone {:.4g}); against the others {:.3g} "
        "on {} "
        "dof{}\n",
        joint_set_name(r.held_out), r.misfit.chi2, r.misfit.points, r.alone.chi2, r.consistency,
        r.consistency_dof,
        r.others_consistency_dof > 0 ? fmt::format(", the others among themselves {:.3g} on {}",
                                                   r.others_consistency, r.others_consistency_dof)
                                     : std::string());
}
}  // namespace

int run_calibrate_joint(const JointArgs& a) {
  if (a.model != "gradient" && a.model != "ngf" && a.model != "both")
    throw InputError(fmt::format("--model {}: must be gradient, ngf or both", a.model));
  if (a.start.empty())
    throw InputError("--joint needs --joint-start CALIBRATION_JSON (the start and held values)");
  JointData data;
  if (!a.uniform_shear.empty())
    data.mu_points = read_joint_mu_points("--joint-uniform-shear", a.uniform_shear);
  if (!a.incline.empty()) data.brackets = read_joint_brackets("--joint-incline", a.incline, data.sigma_deg);
  if (!a.inputs.empty()) {
    std::vector<std::filesystem::path> inputs(a.inputs.begin(), a.inputs.end());
    std::vector<std::string> skipped;
    data.creep_profiles = calibration::read_profile_inputs(inputs, &skipped);
  }
  const json start = read_joint_json("--joint-start", a.start);
  JointOptions base;
  base.bulk.margin = a.bulk_margin, base.bulk.window = a.creep_window,
  base.bulk.measured_pressure = !a.analytic_pressure;
  const auto t0 = std::chrono::steady_clock::now();
  json out = {
      {"program", {{"version", kVersion}, {"git_revision", kGitRevision}}},
      {"inputs",
       {{"bulk_creep", a.inputs},
        {"uniform_shear", a.uniform_shear.empty() ? json(nullptr) : json(a.uniform_shear)},
        {"incline", a.incline.empty() ? json(nullptr) : json(a.incline)},
        {"start", a.start}}},
      {"options",
       {{"bulk_margin", a.bulk_margin},
        {"creep_window", a.creep_window},
        {"pressure", a.analytic_pressure ? "analytic" : "measured where available"},
        {"sigma_deg", data.sigma_deg},
        {"undetermined_ln_error", base.undetermined_ln_error}}},
      {"method",
       "one law fitted to every data set at once: -2 ln L = chi2 of the uniform-shear mu(I) points + chi2 of "
       "the buffered cell's bulk window rates (the bulk_creep estimator's residuals, its edge and bulk rates "
       "fitted per run) + the incline brackets' deviance; then each set predicted by the law fitted to the "
       "others (leave-one-out), beside its own fit alone (docs/joint_fit.md)"}};
  std::vector<std::pair<std::string, JointCalibration>> results;
  for (const std::string key : {"gradient", "ngf"}) {
    if (a.model != "both" && a.model != key) continue;
    JointOptions o = base;
    const JointModel m = key == "gradient" ? JointModel::Gradient : JointModel::Ngf;
    o.start = joint_start("--joint-start", a.start, start, m);
    results.emplace_back(key, calibrate_joint(data, m, o));
    json section = joint_calibration_json(results.back().second);
    section["start"] = o.start;
    out[key] = section;
  }
  out["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::filesystem::path dir(a.out);
  io::check_output_folder(dir);
  io::ensure_directory(dir);
  io::write_file_atomic(dir / "joint_fit.json", io::to_json_text(out));
  io::write_file_atomic(dir / "joint_fit.md", joint_fit_markdown(out));
  if (!a.quiet) {
    std::cout << fmt::format("joint fit: {} mu(I) points, {} bulk runs, {} brackets\n", data.mu_points.size(),
                             data.creep_profiles.size(), data.brackets.size());
    for (const auto& [key, c] : results) print(key, c);
    std::cout << fmt::format("  wrote {}\n", (dir / "joint_fit.json").string());
  }
  return 0;
}

}  // namespace nlrheo::cli
