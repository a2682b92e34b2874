#pragma once
/// A calibration campaign: groups of DEM runs of the shear cell, each group one material.
///
/// File format (TOML; every key is checked, unknown keys are an error naming file and line):
///   [campaign]
///   title = "..."                       optional
///   set   = ["section.key=value", ...]  optional: scene overrides applied to every run
///   [[group]]                           one or more
///   name      = "frictional"            required; a folder name ([A-Za-z0-9._-]), unique
///   scene     = "../scenes/x.toml"      required: a DEM scene file, relative to the campaign
///                                       file, or "embedded:<name>" (a scene compiled into
///                                       the program, e.g. embedded:dem_shear_cell_frictional)
///   calibrate = true                    default true: fit mu(I) and nu from the group's runs
///                                       and predict each run with the calibrated model;
///                                       "mu_only": mu(I) alone from runs that all flow (uniform
///                                       shear: every run enters the fit, no nu, no predictions);
///                                       false: a study (e.g. rigidity), tabulated only
///   rheology_from = "uniform"           optional: mu(I) is not fitted here but taken, with its
///                                       covariance, from that earlier calibrated group; this
///                                       group's runs give nu only (nonlinear_fit is then "nu")
///   alpha     = 1.0                     optional: hold alpha fixed in the mu(I) fit
///   nonlinear_fit = "all"               the non-local fit of the whole profiles (step 4) fits
///                                       "all" of mu_c, b, alpha (unless fixed), nu (default:
///                                       strong buffers bias the sinh-fit mu(I) too) or "nu"
///   wall_exclusion = 7                  d: that fit compares u only farther than this from the
///                                       walls (default 1; see data/campaigns/paper.toml)
///   window_scan = [1, 4, 7, 10]         optional: that fit repeated at these exclusions, a
///                                       diagnostic table in calibration.json and the report
///   creep_mu_c_scan = [0.25, 0.267]     optional: bulk_creep again at these mu_c (b, alpha kept),
///                                       as `nlrheo calibrate --creep-mu-c-scan` (diagnostic)
///   joint_uniform_shear = "..."          optional (calibrated groups): a uniform-shear calibration.json;
///   joint_incline = "..."                and/or a threshold_fit.json: after the group's calibration, one
///                                       law fitted to those sets and this group's bulk creep together
///                                       (joint_fit.json, the report's "Joint calibration";
///                                       docs/joint_fit.md)
///   paper     = { mu_c, b, alpha, nu, nu_error }   optional reference values for the report
///   note      = "..."                   optional: printed under the group's results in the report
///                                       (why it differs from the paper, what to read next)
///   set       = [...]                   optional: overrides for every run of the group
///   runs      = [ { name = "...", set = [...] }, ... ]   required, >= 1, names unique in the group
/// Incline groups ([scene] geometry = "incline") only:
///   predict_from = ["x/calibration.json", ...]  calibrations whose laws predict h_stop(theta)
///   threshold_sigma = 0.5               degrees: the stopping-angle fit's scatter
///   mu_c_table = [ { label = "...", calibration = "x/calibration.json", data = "..." }, ... ]
///                                       optional: the mu_c side-by-side table (mu_c_table.json,
///                                       docs/outputs.md#mu-c-table) of these mu(I) fits and the
///                                       group's threshold fit; rows of the same runs name the
///                                       same `data` (default: the label)
/// A run's overrides are the campaign's, then the group's, then its own; a key given again
/// replaces the earlier value (one entry per key, in first-seen order).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace nlrheo::pipeline {

struct ReferenceValues {  ///< published calibration (the paper's table) for the report
  double mu_c = 0, b = 0, alpha = 0, nu = 0, nu_error = 0;
};

struct CampaignRun {
  std::string name;
  std::vector<std::string> overrides;  ///< merged, "section.key=value"
};

/// A row of an incline group's mu_c table (calibration/mu_c_table.hpp): a calibration.json
/// whose mu(I) fit the report sets beside the group's threshold fit.
struct MuCTableEntry {
  std::string label;                  ///< the row's name in the table
  std::filesystem::path calibration;  ///< calibration.json (relative to the campaign file when read)
  std::string data;                   ///< the data set (rows of the same runs share one); empty: label
};

struct CampaignGroup {
  std::string name;
  std::string scene;                ///< as written in the campaign file
  std::string scene_text;           ///< the scene's TOML
  std::string scene_name;           ///< for messages and run.json (a path, or "<embedded NAME>")
  std::filesystem::path scene_dir;  ///< relative paths inside the scene resolve here
  bool calibrate = true;
  bool mu_only = false;       ///< calibrate = "mu_only" (calibrate is then true)
  std::string rheology_from;  ///< a group named earlier whose mu(I) this group uses; empty: fit here
  std::optional<double> fixed_alpha;
  bool nonlinear_fit_all = true;
  double wall_exclusion = 1.0;
  std::vector<double> window_scan;
  std::vector<double> creep_mu_c_scan;
  /// "gradient" (default) or "both": also NGF (issue 17): mu_s, b with alpha = 1 and A from the
  /// lengths (calibration/ngf_fit.hpp), and every prediction made with both models.
  std::string model = "gradient";
  std::optional<ReferenceValues> paper;
  std::string note;
  std::vector<CampaignRun> runs;
  /// The scene is a DEM incline ([scene] geometry = "incline"): a study (calibrate = false)
  /// whose report brackets h_stop(theta) (pipeline/predict_incline.hpp).
  bool incline = false;
  /// Incline groups: calibration.json files of shear-cell calibrations (relative to the campaign
  /// file) whose laws predict h_stop(theta).
  std::vector<std::filesystem::path> predict_from;
  /// Incline groups: the scatter sigma (degrees) of the stopping-angle fit's likelihood
  /// (calibration/threshold_fit.hpp; docs/nu_estimators.md#stopping-angle).
  double threshold_sigma = 0.5;
  /// Incline groups: calibrations whose mu_c the report tabulates beside the threshold fit's.
  std::vector<MuCTableEntry> mu_c_table;
  /// Calibrated groups: the joint calibration's other sets (estimators/joint_fit.hpp), empty
  /// when not given (relative to the campaign file).
  std::filesystem::path joint_uniform_shear, joint_incline;
};

struct Campaign {
  std::string title;
  std::string source_name;  ///< file path or "<embedded default campaign>"
  std::string text;         ///< the campaign file as read (copied to the output for provenance)
  std::vector<CampaignGroup> groups;
  std::size_t run_count() const;
};

/// Reads and validates a campaign file. InputError naming file, key, value and rule.
Campaign read_campaign_file(const std::filesystem::path& path);
/// The same from text; relative scene paths resolve against `base_dir`.
Campaign read_campaign_text(const std::string& text, const std::string& source_name,
                            const std::filesystem::path& base_dir);
/// The embedded default campaign (data/campaigns/default.toml at build time).
Campaign default_campaign();

/// Merges override lists: later entries replace earlier ones with the same key.
std::vector<std::string> merge_overrides(const std::vector<std::vector<std::string>>& lists);

}  // namespace nlrheo::pipeline
