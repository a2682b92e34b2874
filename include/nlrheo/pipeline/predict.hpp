#pragma once
/// The prediction step: measured shear-cell profiles solved with a given law in their own
/// measured P(z) and tau (estimators/profile_model.hpp), nothing fitted, each beside its data
/// with the residuals and a misfit. The pipeline's stage 4 (predict_group, report.hpp) and
/// `nlrheo predict` (src/cli/predict_command.cpp) both run it. Files: docs/outputs.md#predict.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/estimators/profile_model.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo::pipeline {

/// The laws a prediction solves: `law` (the gradient law, or NGF when that is the law given),
/// and optionally the calibrated NGF beside a gradient law (both models compared: issue 17).
struct PredictionLaws {
  Rheology law;
  std::optional<Rheology> ngf;
};

/// The name of a profile's files: its run folder's name, a data file's stem, and for a file named
/// `profile.csv` (what `nlrheo solve` writes) its folder's name; characters other than letters,
/// digits, '.', '_' and '-' become '_'. Names already in `taken` get a suffix _2, _3 ... and the
/// result is added to `taken`.
std::string profile_label(const std::string& source, std::vector<std::string>& taken);

/// Predicts every profile and writes, in `dir` (created only after every profile was checked:
/// InputError naming the profile, nothing written, on an unusable one), `<label>.csv` per profile
/// with columns z, u_dem, [u_dem_err], u_model, residual (= u_model - u_dem), compared, and with
/// `laws.ngf` u_model_ngf, residual_ngf; with `plot`, predictions_data.json and predictions.png.
/// Returns one row per profile (label, source, status, the misfit: rms_u, chi2_per_point,
/// chi2_per_point_edge, delta_u_dem/model; the model's offset; with NGF "gradient" and "ngf"
/// misfits). A prediction that is not flowing is a row with its message and a warning
/// "<warning_prefix><label>: ...".
nlohmann::json predict_profiles(const std::vector<calibration::ProfileData>& profiles,
                                const PredictionLaws& laws, const ProfileModelOptions& options,
                                const std::filesystem::path& dir, bool plot,
                                const std::string& warning_prefix, std::vector<std::string>& warnings);

/// The rows of predict_profiles as a CSV misfit table (misfit.csv): profile, status, Y_b, tau,
/// points, rms_u, chi2_per_point, chi2_per_point_edge, delta_u_dem, delta_u_model, and with NGF
/// rms_u_ngf, chi2_per_point_ngf. Empty cells where a value does not exist.
std::string misfit_csv(const nlohmann::json& rows, bool ngf);

/// The law a prediction starts from, read from `file`: a calibration.json (`nlrheo calibrate`'s;
/// its top-level law and nu, and NGF by the estimator of nu when both models were calibrated) or
/// a TOML file whose only table is [rheology] (rheology.toml, rheology_ngf.toml, or written by
/// hand). `description` receives what was read (file, kind, parameters, and a calibration's
/// options.wall_exclusion as "wall_exclusion") for summary.json.
/// InputError naming the file and the key on anything else (a law without nu included).
PredictionLaws read_prediction_laws(const std::filesystem::path& file, nlohmann::json& description);

}  // namespace nlrheo::pipeline
