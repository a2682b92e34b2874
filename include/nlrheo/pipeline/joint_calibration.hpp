#pragma once
/// The pipeline's joint calibration of a group with `joint_uniform_shear` / `joint_incline`
/// (campaign_file.hpp; docs/joint_fit.md): after the group's calibration, one law fitted to its
/// bulk creep and those sets together, each model the group calibrates, with the leave-one-out
/// table; and the report's section that shows it.
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/pipeline/report.hpp"

namespace nlrheo::pipeline {

/// Fits, writes `dir`/joint_fit.json and joint_fit.md, returns the JSON. `calibration` (the
/// group's calibration.json) starts every fit. InputError for an unreadable joint file (naming
/// the group's key); NumericalError as the fit's.
nlohmann::json joint_calibrate_group(const CampaignGroup& g,
                                     const std::vector<calibration::ProfileData>& profiles,
                                     const nlohmann::json& calibration, const std::filesystem::path& dir);

/// Appends "## Joint calibration" with each such group's tables; nothing when no group has one.
void joint_calibration_section(std::ostringstream& md, const ReportInput& in);

}  // namespace nlrheo::pipeline
