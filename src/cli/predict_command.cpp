// `nlrheo predict RHEOLOGY INPUT... -o OUT [--wall-exclusion D] [--analytic-pressure]`: the
// pipeline's prediction step on its own (include/nlrheo/pipeline/predict.hpp). A calibrated law
// (calibrate's calibration.json or rheology.toml, or any [rheology] table) and measured profiles
// (dem run folders, profile files with metadata, folders `nlrheo solve` wrote) in; each profile
// solved with the law in its own P(z) and tau, beside its data, with residuals and a misfit table
// out. Files: docs/outputs.md#predict.
//
// Sample run:
//   nlrheo calibrate data/calibration/synthetic/* -o calib/
//   nlrheo predict calib/rheology.toml data/calibration/synthetic/*Y1.* -o predicted/
// (the synthetic cells below yield have uniform P: Y < 1 at their walls, no local-wall prediction)
//
// Every input is read and checked before the output folder is created: bad input is one line,
// exit 2, nothing written. No profile with a flowing prediction is a failure (exit 3).
#include <cmath>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/pipeline/predict.hpp"

namespace nlrheo::cli {

namespace {

struct PredictArgs {
  std::string rheology;
  std::vector<std::string> inputs;
  std::string out = "out-predict";
  double wall_exclusion = 1.0;
  bool wall_exclusion_given = false;
  bool analytic_pressure = false, no_plot = false, quiet = false;
};

std::string cell(const nlohmann::json& row, const char* key, const char* format) {
  if (!row.contains(key) || !row[key].is_number()) return "-";
  return fmt::format(fmt::runtime(format), row[key].get<double>());
}

int run_predict(PredictArgs a) {
  if (!(a.wall_exclusion >= 0) || !std::isfinite(a.wall_exclusion))
    throw InputError(fmt::format("--wall-exclusion {}: must be >= 0 (d)", a.wall_exclusion));
  nlohmann::json law;
  const pipeline::PredictionLaws laws = pipeline::read_prediction_laws(a.rheology, law);
  // A calibration compares its own bins: by default predict compares the same ones.
  if (!a.wall_exclusion_given && law.contains("wall_exclusion"))
    a.wall_exclusion = law["wall_exclusion"].get<double>();
  std::vector<std::filesystem::path> inputs(a.inputs.begin(), a.inputs.end());
  std::vector<std::string> skipped;
  const auto profiles = calibration::read_profile_inputs(inputs, &skipped);
  for (const auto& s : skipped) warn(s);
  const std::filesystem::path out(a.out);
  io::check_output_folder(out);

  ProfileModelOptions mo;
  mo.wall_exclusion = a.wall_exclusion;
  mo.measured_pressure = !a.analytic_pressure;
  std::vector<std::string> warnings;
  const nlohmann::json rows = pipeline::predict_profiles(profiles, laws, mo, out, !a.no_plot, "", warnings);
  for (const auto& w : warnings) warn(w);

  // Pooled over the flowing predictions: rms of u_model - u_data and chi2 per point.
  double sq = 0, chi2 = 0;
  int points = 0, flowing = 0;
  for (const auto& r : rows) {
    if (r["status"] != "flowing" || !r["rms_u"].is_number()) continue;
    const int n = r["points"].get<int>();
    sq += r["rms_u"].get<double>() * r["rms_u"].get<double>() * n;
    chi2 += r["chi2_per_point"].get<double>() * n;
    points += n, ++flowing;
  }
  nlohmann::json summary;
  summary["rheology"] = law;
  summary["inputs"] = a.inputs;
  summary["options"] = {{"wall_exclusion", a.wall_exclusion}, {"analytic_pressure", a.analytic_pressure}};
  summary["profiles"] = rows;
  summary["misfit"] = {{"profiles", rows.size()},
                       {"flowing", flowing},
                       {"points", points},
                       {"rms_u", points > 0 ? std::sqrt(sq / points) : std::nan("")},
                       {"chi2_per_point", points > 0 ? chi2 / points : std::nan("")}};
  summary["warnings"] = warnings;
  summary["units"] = "the profiles' own: z in d, u in the data's velocity unit, tau and P in its stress unit";
  summary["version"] = kVersion;
  summary["git_revision"] = kGitRevision;
  io::write_file_atomic(out / "misfit.csv", pipeline::misfit_csv(rows, laws.ngf.has_value()));
  io::write_file_atomic(out / "summary.json", io::to_json_text(summary));

  if (!a.quiet) {
    std::cout << fmt::format("{:<24} {:>8} {:>9} {:>6} {:>11} {:>11} {:>11}\n", "profile", "status", "Y_b",
                             "points", "rms_u", "chi2/point", "edge chi2");
    for (const auto& r : rows)
      std::cout << fmt::format("{:<24} {:>8} {:>9} {:>6} {:>11} {:>11} {:>11}\n", r["run"].get<std::string>(),
                               r["status"].get<std::string>(), cell(r, "Y_b", "{:.4g}"),
                               cell(r, "points", "{:.0f}"), cell(r, "rms_u", "{:.3g}"),
                               cell(r, "chi2_per_point", "{:.3g}"), cell(r, "chi2_per_point_edge", "{:.3g}"));
    if (points > 0)
      std::cout << fmt::format("all {} flowing: rms_u = {:.3g}, chi2/point = {:.3g} over {} points{}\n",
                               flowing, std::sqrt(sq / points), chi2 / points, points,
                               laws.ngf ? " (NGF beside it: misfit.csv, summary.json)" : "");
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  if (flowing == 0)
    throw NumericalError(fmt::format("no profile has a flowing prediction ({} profiles; see {})", rows.size(),
                                     (out / "summary.json").string()));
  return kExitOk;
}

}  // namespace

Subcommand add_predict_command(CLI::App& app) {
  auto args = std::make_shared<PredictArgs>();
  CLI::App* sub = app.add_subcommand(
      "predict",
      "Solve each measured profile with a given law (nothing fitted) and compare: the pipeline's prediction\n"
      "step on its own. RHEOLOGY is a calibration.json of `nlrheo calibrate` (its law and nu; NGF beside it\n"
      "when both models were calibrated) or a TOML file with only a [rheology] table (rheology.toml).\n"
      "Each INPUT is as for calibrate: an `nlrheo dem` run folder, a profile file with FILE.meta.toml, or\n"
      "a folder `nlrheo solve` wrote for a shear cell. OUT gets <profile>.csv (z, u_dem, u_model, residual,\n"
      "compared), misfit.csv, summary.json and predictions.png.");
  sub->add_option("rheology", args->rheology, "calibration.json or a [rheology] TOML file")->required();
  sub->add_option("inputs", args->inputs, "Profile inputs (run folders, profile files, metadata files)")
      ->required();
  auto* we = sub->add_option("--wall-exclusion", args->wall_exclusion,
                             "Compare only bins farther than this (d) from the walls (default: a "
                             "calibration.json's own, else 1 as calibrate's)");
  sub->add_flag("--analytic-pressure", args->analytic_pressure,
                "Use the analytic buffer P(z) (P_b, P_w) even where P(z) was measured");
  sub->add_option("-o,--out", args->out, "Output folder")->capture_default_str();
  sub->add_flag("--no-plot", args->no_plot, "Do not make predictions.png");
  sub->add_flag("-q,--quiet", args->quiet, "Print nothing on success");
  return {sub, [args, we] {
            args->wall_exclusion_given = we->count() > 0;
            return run_predict(*args);
          }};
}

}  // namespace nlrheo::cli
