#pragma once
/// The pipeline's prediction stage (4) and its report (5): report.md and pipeline.json.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibration_summary.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/pipeline/campaign_file.hpp"

namespace nlrheo::pipeline {

struct GroupReport {
  const CampaignGroup* group = nullptr;
  std::vector<std::filesystem::path> run_dirs;
  bool calibrated = false;
  std::string calibration_error;            ///< why a calibrate group has no calibration
  nlohmann::json calibration;               ///< calibration.json (the detail)
  calibration::CalibrationSummary summary;  ///< its headline, typed
  nlohmann::json predictions;               ///< predict_group's rows
  nlohmann::json study;                     ///< study rows (calibrate = false)
  nlohmann::json joint;                     ///< joint_fit.json (pipeline/joint_calibration.hpp), or null
};

struct ReportInput {
  const Campaign* campaign = nullptr;
  std::filesystem::path out;
  std::vector<GroupReport> groups;
  std::vector<std::string> warnings;
  bool plots = true;  ///< the stages wrote their PNGs (the report links them)
};

/// Stage 4: every profile of a calibrated group solved with the calibrated continuum model
/// (measured P(z) and tau; estimators/profile_model.hpp), `calibration` being the group's
/// calibration (its top-level mu_c, b, alpha, nu, and NGF when calibrated). Writes <group>/predictions/<run>.csv
/// and predictions.png; returns one row per run (status, chi2 per point, rms deviation).
nlohmann::json predict_group(const CampaignGroup& g, const std::vector<calibration::ProfileData>& profiles,
                             const calibration::CalibrationSummary& calibration,
                             const std::filesystem::path& out, bool plot, std::vector<std::string>& warnings);

/// Stage 5: writes report.md and pipeline.json (returned).
nlohmann::json write_report(const ReportInput& in);

}  // namespace nlrheo::pipeline
