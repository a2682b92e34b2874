// `nlrheo calibrate INPUT... -o OUT [--alpha A] [--include-degenerate]`: mu(I) and nu from a set
// of shear-cell velocity profiles (issue 6, steps 1-3; see include/nlrheo/calibration/campaign.hpp).
//
// Sample runs:
//   nlrheo calibrate data/calibration/synthetic/* -o calib/
//   nlrheo calibrate run_Y0.8/ run_Y1.5/ ... --alpha 1 -o calib/
//
// Every input is read and validated, and the fits are done, before the output folder is created:
// a bad input is one line and exit 2 with nothing written.
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/calibration/campaign.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"

namespace nlrheo::cli {

namespace {
struct CalibrateArgs {
  std::vector<std::string> inputs;
  std::string out = "out-calibrate";
  double alpha = 0;
  bool include_degenerate = false, no_plot = false, quiet = false;
  double linear_window_max = 0.1;
};

int run_calibrate_command(const CalibrateArgs& a, bool alpha_given) {
  calibration::CampaignOptions opt;
  if (alpha_given) {
    if (!(a.alpha > 0) || !std::isfinite(a.alpha)) throw InputError(fmt::format("--alpha = {}: must be > 0", a.alpha));
    opt.fixed_alpha = a.alpha;
  }
  if (!(a.linear_window_max > 0)) throw InputError(fmt::format("--linear-window = {}: must be > 0", a.linear_window_max));
  opt.linear_window_max = a.linear_window_max;
  opt.include_degenerate = a.include_degenerate;

  std::vector<std::filesystem::path> inputs(a.inputs.begin(), a.inputs.end());
  std::vector<std::string> skipped;
  const auto profiles = calibration::read_profile_inputs(inputs, &skipped);
  for (const auto& s : skipped) warn(s);
  const auto r = calibration::calibrate(profiles, opt);

  nlohmann::json data = nlohmann::json::array();
  for (std::size_t k = 0; k < profiles.size(); ++k) {
    const auto& p = profiles[k];
    data.push_back({{"source", p.source}, {"z", p.z}, {"u", p.u}, {"u_err", p.u_err}, {"H", p.H}});
  }

  const std::filesystem::path out(a.out);
  io::ensure_directory(out);
  io::write_file_atomic(out / "calibration.json", io::to_json_text(calibration::campaign_json(r, opt)));
  io::write_file_atomic(out / "profiles_data.json", io::to_json_text(data));
  io::write_file_atomic(out / "rheology.toml", calibration::rheology_toml(r));
  if (!a.no_plot) {
    const auto plot = io::run_plot("calibration", {(out / "calibration.json").string(), (out / "profiles_data.json").string(),
                                                   out.string()});
    if (!plot.ok) warn(plot.message);
  }
  for (const auto& w : r.warnings) warn(w);
  if (!a.quiet) {
    int flagged = 0;
    for (const auto& p : r.profiles) flagged += p.degenerate || p.nonlinear;
    std::cout << fmt::format("{} profiles ({} flagged degenerate or outside the linear regime; see calibration.json)\n", r.profiles.size(), flagged);
    std::cout << fmt::format("  mu_c  = {:.6g} +- {:.2g}\n  b     = {:.6g} +- {:.2g}\n  alpha = {:.6g} +- {:.2g}{}\n",
                             r.mu_fit.mu_c.value, r.mu_fit.mu_c.error, r.mu_fit.b.value, r.mu_fit.b.error,
                             r.mu_fit.alpha.value, r.mu_fit.alpha.error, opt.fixed_alpha ? " (fixed)" : "");
    std::cout << fmt::format("  nu    = {:.6g} +- {:.2g}  (from l_< and l_>: {} points below yield, {} above)\n", r.nu.value,
                             r.nu.error, r.nu_fit.points_below, r.nu_fit.points_above);
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  return kExitOk;
}
}  // namespace

Subcommand add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Fit mu(I) = mu_c + b I^alpha and nu from shear-cell profiles (calibration.json, rheology.toml, plots).\n"
      "Each INPUT is an `nlrheo dem` run folder, or a profile file FILE with metadata FILE.meta.toml (keys tau,\n"
      "P_b, H, Delta; optional format = lammps|csv, z_column, velocity_column, velocity_error_column, z_center,\n"
      "tau_err, P_b_err, d, rho), or that metadata file. LAMMPS files are fix ave/chunk bin/1d output, averaged\n"
      "over their timesteps. Documentation files (.md, .txt, .png, .json ...) are skipped.");
  sub->add_option("inputs", args->inputs, "Profile inputs (run folders, profile files, metadata files)")->required();
  auto* alpha = sub->add_option("--alpha", args->alpha, "Fix the exponent alpha (default: fitted)");
  sub->add_flag("--include-degenerate", args->include_degenerate,
                "Also use degenerate fits (l > H/2) and fits outside the linear regime (they stay flagged)");
  sub->add_option("--linear-window", args->linear_window_max,
                  "Largest linear-window measure of the bulk edge for a length to enter the nu fit")
      ->capture_default_str();
  sub->add_option("-o,--out", args->out, "Output folder")->capture_default_str();
  sub->add_flag("--no-plot", args->no_plot, "Do not make the PNG plots");
  sub->add_flag("-q,--quiet", args->quiet, "Print nothing on success");
  return {sub, [args, alpha] { return run_calibrate_command(*args, alpha->count() > 0); }};
}

}  // namespace nlrheo::cli
