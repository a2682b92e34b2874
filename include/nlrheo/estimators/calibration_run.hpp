#pragma once
/// One calibration, steps 1-4 of issue 6, and its output folder: what `nlrheo calibrate` and
/// each calibrated group of `nlrheo pipeline` run, so both give the same calibration.json.
///   steps 1-3  calibration::calibrate (sinh fits, mu(I), nu_linear; calibrate_steps.hpp)
///   step 4     fit_nonlinear (the whole profiles, our own solver; nonlinear_fit.hpp), started
///              from the step-2 law and nu_linear (or `start_nu` when no length is usable), and
///              from each of `extra_starts` (e.g. a published calibration): Levenberg-Marquardt
///              finds the minimum of its basin only, and a step-2 law from a few noisy sinh fits
///              can sit in the wrong one. The converged fit of lowest chi2 wins; every start is
///              listed in calibration.json (nu_nonlinear.starts).
/// The top-level values of calibration.json are the non-local ones when that fit converged
/// with finite errors (apply_nonlinear_fit), else steps 1-3's.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibrate_steps.hpp"
#include "nlrheo/estimators/bulk_creep_fit.hpp"
#include "nlrheo/estimators/nonlinear_fit.hpp"
#include "nlrheo/estimators/nu_estimates.hpp"

namespace nlrheo {

/// The options of CalibrationOptions that a caller spells its own way (a flag of `nlrheo
/// calibrate`, a key of a campaign group): validate() names them through the caller.
enum class CalibrationKey {
  Alpha,
  LinearWindow,
  WallExclusion,
  WindowScan,
  GivenLaw,
  MuOnly,
  NonlinearFit,
  BulkMargin,
  CreepWindow,
  CreepMuCScan,
  NuEstimator
};
/// How the caller names a key in messages: "--alpha", "group.g.alpha".
using CalibrationKeyName = std::function<std::string(CalibrationKey)>;
/// The member a key sets ("steps.fixed_alpha"): the name for callers with no spelling of their own.
std::string member_name(CalibrationKey key);

/// One rule the options break: the key at fault (where the caller may point) and the rule, worded
/// to follow that key's name ("= -1: must be > 0"; other keys it mentions are named by the caller).
struct BrokenRule {
  CalibrationKey key;
  std::string text;
};

struct CalibrationOptions {
  calibration::StepsOptions steps;  ///< steps 1-3 (fixed alpha, degenerate fits, linear window)
  bool nonlinear = true;            ///< step 4
  NonlinearFitParameters nonlinear_parameters = NonlinearFitParameters::Nu;
  double wall_exclusion = 1.0;     ///< d; bins this close to a wall are not compared
  bool analytic_pressure = false;  ///< use P_b, P_w even where P(z) was measured
  double start_nu = 5.0;           ///< step 4's start when there is no linear estimate
  /// mu(I) only (steps 1-2): for profiles without relaxation lengths, e.g. uniform shear with
  /// no buffers. nu is null in calibration.json, step 4 is off and no rheology.toml is written
  /// (the law is incomplete without nu).
  bool mu_only = false;
  std::vector<Rheology> extra_starts;  ///< further starts of step 4 (power laws)
  /// Diagnostic: step 4 again at each of these wall exclusions (d), started from its result,
  /// as calibration.json "window_scan" rows (parameters, errors, chi2, dof). A nu that moves
  /// with the window means the model does not describe the profiles near the walls.
  std::vector<double> window_scan;
  /// The bulk_creep estimator (bulk_creep_fit.hpp); off with mu_only.
  bool bulk_creep = true;
  BulkCreepOptions bulk_creep_options;
  /// Diagnostic: bulk_creep again with mu_c set to each of these values (b, alpha kept), as
  /// nu_estimates.bulk_creep.mu_c_scan rows (combined nu, its error, the chi2 of the runs about
  /// it). Below yield a creep decay fixes l_<^2 = nu / (1 - Y_b), so a wrong mu_c makes the
  /// per-run nu drift with Y_b; the scan shows at which yield point the runs agree.
  std::vector<double> creep_mu_c_scan;
  /// whole_profile per run: step 4 (nu only) on each profile alone, for nu_estimates' per_run.
  bool whole_profile_per_run = true;
  /// The top-level nu: "auto", or an estimator of nu_estimator_names() (nu_estimates.hpp).
  std::string nu_estimator = "auto";

  /// Every rule these options break, in a fixed order. The rules are the calibration's, so
  /// `nlrheo calibrate` and a campaign file check the same ones with the same words.
  std::vector<BrokenRule> broken_rules(const CalibrationKeyName& name = member_name) const;
  /// InputError "<name(key)> <text>" for the first broken rule.
  void validate(const CalibrationKeyName& name = member_name) const;
};

struct Calibration {
  std::vector<calibration::ProfileData> profiles;
  calibration::StepsResult steps;
  NonlinearFitResult nonlinear;                   ///< empty when options.nonlinear is false
  BulkCreepResult bulk_creep;                     ///< empty when options.bulk_creep is false
  std::vector<NonlinearFitResult> whole_per_run;  ///< one per profile (whole_profile_per_run)
  nlohmann::json json;                            ///< calibration.json
  nlohmann::json plot_data;  ///< profiles_data.json (data and model curves for the plots)
};

/// InputError if the options break a rule (validate) or the profiles cannot be calibrated (too few
/// usable points; calibrate_steps.hpp),
/// NumericalError if no estimate of nu results (unless options.mu_only).
Calibration run_calibration(std::vector<calibration::ProfileData> profiles,
                            const CalibrationOptions& options);

/// Writes calibration.json, profiles_data.json, rheology.toml, local_rates/<run>.csv (the bulk's
/// window shear rates, the bulk_creep model through the same windows and the local length
/// l_loc = 1/|d ln gamma_dot/dz| between windows) and (plot) mu_I.png, ell_Y.png, profiles.png,
/// nu_by_run.png into `dir`. A failed plot is returned as a warning, not thrown.
std::vector<std::string> write_calibration(const std::filesystem::path& dir, const Calibration& c, bool plot);

}  // namespace nlrheo
