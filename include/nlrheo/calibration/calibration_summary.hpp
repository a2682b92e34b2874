#pragma once
/// The headline of a calibration.json, typed: the calibrated law and nu with their errors, every
/// estimator's combined nu, and NGF's parameters when both models were calibrated. It is what
/// `nlrheo calibrate` prints, what the pipeline predicts with and tabulates, and what
/// pipeline.json carries. One place knows those keys: `from_json` reads them from a
/// calibration.json (this program's or a file's), `to_json` writes the headline back.
/// The full detail (per-run rows, fits, diagnostics) stays in calibration.json.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo::calibration {

/// A value and its standard error; NaN where calibration.json has null (no estimate).
struct Estimate {
  double value = std::numeric_limits<double>::quiet_NaN();
  double error = std::numeric_limits<double>::quiet_NaN();
};

/// mu_c, b or alpha of the law: "fixed" (alpha given by --alpha), method "given" and its
/// source when the law came with the data, "nonlinear" when the whole-profile fit moved it.
struct LawParameter : Estimate {
  std::optional<bool> fixed;  ///< written for alpha only
  std::string method, source;
};

/// One estimator's combined value of nu, or of NGF's A (docs/nu_estimators.md). The error is
/// the runs' scatter when the estimator reports one (error_scatter: larger than the statistical
/// error when the runs disagree).
struct EstimatorValue {
  std::string name;
  Estimate estimate;
  int n_profiles = 0;
};

/// NGF's calibrated parameters (docs/physics.md#ngf): A is the sinh-length value (rheology.toml's),
/// `n_profiles` the profiles it comes from; `A_estimates` A by each estimator.
struct NgfSummary {
  Estimate A, mu_s, b;
  int n_profiles = 0;
  std::vector<EstimatorValue> A_estimates;
  /// A by `estimator` when that has a value, else by sinh_lengths (its A_estimates entry, or the
  /// top-level A and n_profiles when there is none): value, error, profiles and the name used.
  EstimatorValue A_by(const std::string& estimator) const;
};

struct CalibrationSummary {
  LawParameter mu_c, b, alpha;
  Estimate nu;            ///< the top-level nu (NaN with --mu-only)
  std::string nu_method;  ///< "linear", "nonlinear", "bulk_creep", "none (mu_only)" ...
  std::string nu_estimator, nu_why;
  std::vector<EstimatorValue> nu_estimates;  ///< in the order of nu_estimates' keys
  std::optional<NgfSummary> ngf;             ///< when NGF was calibrated and A has a value

  /// InputError naming the key when mu_c, b, alpha or nu is missing or not an estimate.
  static CalibrationSummary from_json(const nlohmann::json& calibration_json);
  nlohmann::json to_json() const;

  PowerLaw law() const { return PowerLaw{mu_c.value, b.value, alpha.value}; }
  /// The calibrated gradient-model rheology (its nu NaN with --mu-only).
  Rheology rheology() const;
  /// The calibrated NGF rheology, when there is one: A by `estimator` (ngf.A_estimates), else the
  /// top-level A. The pipeline compares the models with A by the estimator of the gradient law's nu.
  std::optional<Rheology> ngf_rheology(const std::string& estimator = "") const;
};

}  // namespace nlrheo::calibration
