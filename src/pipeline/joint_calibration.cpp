// The pipeline's joint calibration and its report section; see
// include/nlrheo/pipeline/joint_calibration.hpp.
#include "nlrheo/pipeline/joint_calibration.hpp"

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"
#include "nlrheo/estimators/joint_fit.hpp"
#include "nlrheo/estimators/joint_inputs.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::pipeline {

nlohmann::json joint_calibrate_group(const CampaignGroup& g,
                                     const std::vector<calibration::ProfileData>& profiles,
                                     const nlohmann::json& calibration, const std::filesystem::path& dir) {
  const std::string key = fmt::format("group.{}.", g.name);
  JointData data;
  if (!g.joint_uniform_shear.empty())
    data.mu_points = read_joint_mu_points(key + "joint_uniform_shear", g.joint_uniform_shear.string());
  if (!g.joint_incline.empty())
    data.brackets = read_joint_brackets(key + "joint_incline", g.joint_incline.string(), data.sigma_deg);
  data.creep_profiles = profiles;
  JointOptions base;  // the bulk as the group's bulk_creep saw it (the calibration's defaults)
  nlohmann::json out = {
      {"program", {{"version", kVersion}, {"git_revision", kGitRevision}}},
      {"inputs",
       {{"bulk_creep", nlohmann::json::array()},
        {"uniform_shear", g.joint_uniform_shear.empty() ? nlohmann::json(nullptr)
                                                        : nlohmann::json(g.joint_uniform_shear.string())},
        {"incline",
         g.joint_incline.empty() ? nlohmann::json(nullptr) : nlohmann::json(g.joint_incline.string())},
        {"start", (std::filesystem::path(g.name) / "calibration" / "calibration.json").string()}}},
      {"options",
       {{"bulk_margin", base.bulk.margin},
        {"creep_window", base.bulk.window},
        {"pressure", "measured where available"},
        {"sigma_deg", data.sigma_deg},
        {"undetermined_ln_error", base.undetermined_ln_error}}},
      {"method",
       "the joint calibration of docs/joint_fit.md, run by the pipeline after the group's calibration"}};
  for (const auto& p : profiles) out["inputs"]["bulk_creep"].push_back(p.source);
  const std::vector<std::pair<std::string, JointModel>> models =
      g.model == "both" ? std::vector<std::pair<std::string, JointModel>>{{"gradient", JointModel::Gradient},
                                                                          {"ngf", JointModel::Ngf}}
                        : std::vector<std::pair<std::string, JointModel>>{{"gradient", JointModel::Gradient}};
  for (const auto& [name, m] : models) {
    JointOptions o = base;
    o.start = joint_start(key + "calibration", "calibration.json", calibration, m);
    nlohmann::json section = joint_calibration_json(calibrate_joint(data, m, o));
    section["start"] = o.start;
    out[name] = section;
  }
  io::write_file_atomic(dir / "joint_fit.json", io::to_json_text(out));
  io::write_file_atomic(dir / "joint_fit.md", joint_fit_markdown(out));
  return out;
}

void joint_calibration_section(std::ostringstream& md, const ReportInput& in) {
  bool any = false;
  for (const auto& g : in.groups) {
    if (g.joint.is_null()) continue;
    if (!any)
      md << "## Joint calibration\n\n"
            "One law fitted to a group's bulk creep and the campaign's other sets of the same material "
            "together, then each set predicted by the law of the others (docs/joint_fit.md): a set's chi2 is "
            "its -2 ln L above the saturated value; \"held out vs the others\" and \"the others among "
            "themselves\" are chi2s on their dof when one law holds.\n\n";
    any = true;
    md << "### " << g.group->name << " (" << g.group->name << "/calibration/joint_fit.json)\n\n"
       << joint_fit_markdown(g.joint);
  }
}

}  // namespace nlrheo::pipeline
