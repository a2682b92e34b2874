// `nlrheo calibrate INPUT... -o OUT [--alpha A] [--include-degenerate] [--no-nonlinear]
//  [--nonlinear-fit all|nu] [--wall-exclusion D] [--analytic-pressure]`: mu(I) and nu from a set
// of shear-cell velocity profiles (issue 6, steps 1-3: include/nlrheo/calibration/calibrate_steps.hpp;
// step 4, the non-local fit of the whole profiles with our own solver in the measured P(z) and
// tau: include/nlrheo/estimators/nonlinear_fit.hpp).
//
// calibration.json keeps nu_linear and gains nu_nonlinear; the top-level nu is the non-local
// estimate when that fit converged (nu.method = "nonlinear"), else the linear one (method
// "linear"); with --nonlinear-fit all (the default, as in campaign files), mu_c, b (and alpha
// unless --alpha) too, the step-2 values kept under mu_law_local_fit. rheology.toml takes the
// top-level values. The default is `all` because the step-2 mu(I) fit rests on sinh-fit rates
// that buffers bias and on as few as n_free + 1 points: holding mu(I) there (`nu`) turned exact
// profiles into a wrong law (issue 28). With --rheology mu(I) is given, so the default is `nu`.
//
// Sample runs:
//   nlrheo calibrate data/calibration/synthetic/* -o calib/
//   nlrheo calibrate run_Y0.8/ run_Y1.5/ ... --alpha 1 -o calib/
//
// Every input is read and validated, and the fits are done, before the output folder is created:
// a bad input is one line and exit 2 with nothing written.
#include <cmath>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "calibrate_incline.hpp"
#include "calibrate_joint.hpp"
#include "commands.hpp"
#include "nlrheo/calibration/calibration_summary.hpp"
#include "nlrheo/calibration/ngf_fit.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/estimators/calibration_run.hpp"
#include "nlrheo/estimators/ngf_estimates.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo::cli {

namespace {
struct CalibrateArgs {
  std::vector<std::string> inputs;
  std::string out = "out-calibrate";
  double alpha = 0;
  bool include_degenerate = false, no_plot = false, quiet = false;
  double linear_window_max = 0.1;
  bool no_nonlinear = false, analytic_pressure = false, mu_only = false, all_flowing = false;
  std::string nonlinear_fit;  ///< empty: the default (all; nu with --rheology)
  double wall_exclusion = 1.0;
  std::vector<double> window_scan;
  std::string rheology;  ///< --rheology FILE: mu(I) given
  double bulk_margin = 0, creep_window = 2.0;
  std::string nu_estimator = "auto";
  std::vector<double> creep_mu_c_scan;
  std::string model = "gradient";  ///< --model: gradient (today's outputs), ngf or both
  bool incline = false;            ///< --incline: the inputs are DEM incline runs (stopping angles)
  double threshold_sigma = 0.5;    ///< --threshold-sigma (degrees)
  bool joint = false;              ///< --joint: one law for uniform shear, bulk creep and incline
  std::string joint_uniform_shear, joint_incline, joint_start;
};

/// The [rheology] table of a rheology.toml (as calibrate writes it; nothing else in the file):
/// a power law is needed (the estimators' models are written for it); its nu only starts the fits.
Rheology read_given_law(const std::string& file) {
  ParamReader p = ParamReader::from_file(file);
  const Rheology r = read_rheology(p);
  p.finish();
  if (r.is_ngf())
    throw InputError(
        fmt::format("--rheology {}: rheology.model = \"ngf\": the given law must be the gradient "
                    "model's power law (mu_c, b, alpha)",
                    file));
  if (!std::holds_alternative<PowerLaw>(r.law))
    throw InputError(
        fmt::format("--rheology {}: rheology.law = \"jop\": must be \"power\" (mu_c, b, alpha)", file));
  return r;
}

/// The flag of each calibration option, for CalibrationOptions::validate's messages.
std::string flag_name(CalibrationKey key) {
  switch (key) {
    case CalibrationKey::Alpha: return "--alpha";
    case CalibrationKey::LinearWindow: return "--linear-window";
    case CalibrationKey::WallExclusion: return "--wall-exclusion";
    case CalibrationKey::WindowScan: return "--window-scan";
    case CalibrationKey::GivenLaw: return "--rheology";
    case CalibrationKey::MuOnly: return "--mu-only";
    case CalibrationKey::NonlinearFit: return "--nonlinear-fit";
    case CalibrationKey::BulkMargin: return "--bulk-margin";
    case CalibrationKey::CreepWindow: return "--creep-window";
    case CalibrationKey::CreepMuCScan: return "--creep-mu-c-scan";
    case CalibrationKey::NuEstimator: return "--nu-estimator";
  }
  return member_name(key);
}

int run_calibrate_command(const CalibrateArgs& a, bool alpha_given) {
  if (a.incline) return run_calibrate_incline(a.inputs, a.out, a.threshold_sigma, a.quiet);
  if (a.joint)
    return run_calibrate_joint({a.inputs, a.joint_uniform_shear, a.joint_incline, a.joint_start, a.model,
                                a.bulk_margin, a.creep_window, a.analytic_pressure, a.out, a.quiet});
  CalibrationOptions opt;
  if (alpha_given) opt.steps.fixed_alpha = a.alpha;
  opt.steps.linear_window_max = a.linear_window_max;
  opt.steps.include_degenerate = a.include_degenerate;
  opt.steps.all_flowing = a.all_flowing;
  opt.nonlinear = !a.no_nonlinear && !a.mu_only;
  opt.mu_only = a.mu_only;
  const std::string nonlinear_fit = !a.nonlinear_fit.empty() ? a.nonlinear_fit
                                    : a.rheology.empty()     ? "all"
                                                             : "nu";
  opt.nonlinear_parameters =
      nonlinear_fit == "all" ? NonlinearFitParameters::All : NonlinearFitParameters::Nu;
  opt.wall_exclusion = a.wall_exclusion;
  opt.analytic_pressure = a.analytic_pressure;
  opt.window_scan = a.window_scan;
  if (!a.rheology.empty()) {
    const Rheology given = read_given_law(a.rheology);
    opt.steps.given_law = std::get<PowerLaw>(given.law);
    if (given.nu > 0) opt.start_nu = given.nu;  // the file's nu only starts the fits
  }
  opt.bulk_creep = !a.mu_only;
  opt.bulk_creep_options.margin = a.bulk_margin;
  opt.bulk_creep_options.window = a.creep_window;
  opt.nu_estimator = a.nu_estimator;
  opt.creep_mu_c_scan = a.creep_mu_c_scan;
  opt.validate(flag_name);  // the same rules, and words, as a campaign group's

  // --model ngf|both: NGF's local law is mu_s + b I, so its mu_s and b are the fit with alpha = 1,
  // and A comes from the estimators of nu with NGF as their model (estimators/ngf_estimates.hpp).
  const bool ngf = a.model != "gradient";
  if (ngf && alpha_given && a.alpha != 1)
    throw InputError(
        fmt::format("--alpha {}: --model {} fits NGF's local law mu_s + b I (alpha = 1); give "
                    "--alpha 1 or leave it out",
                    a.alpha, a.model));
  if (ngf && !a.rheology.empty())
    throw InputError(fmt::format("--rheology {}: not supported with --model {}", a.rheology, a.model));
  if (ngf && a.mu_only)
    throw InputError(fmt::format("--mu-only: --model {} needs the profiles' lengths for NGF's A", a.model));
  CalibrationOptions opt_ngf = opt;
  opt_ngf.steps.fixed_alpha = 1.0;

  std::vector<std::filesystem::path> inputs(a.inputs.begin(), a.inputs.end());
  std::vector<std::string> skipped;
  auto profiles = calibration::read_profile_inputs(inputs, &skipped);
  for (const auto& s : skipped) warn(s);
  // A by every estimator of nu with NGF as the model (estimators/ngf_estimates.hpp).
  const nlohmann::json ngf_json = ngf ? calibrate_ngf(profiles, opt) : nlohmann::json();
  Calibration c = run_calibration(std::move(profiles), a.model == "ngf" ? opt_ngf : opt);
  if (ngf) {
    c.json["ngf"] = ngf_json;
    c.json["options"]["model"] = a.model;
  }
  const auto& r = c.steps;
  const auto& nl = c.nonlinear;
  nlohmann::json& cal = c.json;
  if (!a.rheology.empty()) cal["options"]["rheology_given"] = a.rheology;

  const std::filesystem::path out(a.out);
  for (const auto& w : write_calibration(out, c, !a.no_plot)) warn(w);
  if (ngf && ngf_json["A"]["value"].is_number()) {
    // ngf: rheology.toml is the NGF table; both: the gradient table stays, NGF's goes beside it
    // (a scene reads one [rheology] table).
    const std::string header =
        fmt::format("nlrheo calibrate {} ({}): NGF, paste into a scene", kVersion, kGitRevision);
    io::write_file_atomic(out / (a.model == "ngf" ? "rheology.toml" : "rheology_ngf.toml"),
                          calibration::ngf_rheology_toml(ngf_json, header));
  } else if (ngf) {
    warn("NGF: no profile usable for A; no NGF rheology table written");
  }
  for (const auto& w : cal["warnings"]) warn(w.get<std::string>());
  if (!a.quiet) {
    int flagged = 0;
    for (const auto& p : r.profiles) flagged += p.degenerate || p.nonlinear;
    std::cout << fmt::format(
        "{} profiles ({} flagged degenerate or outside the linear regime; see calibration.json)\n",
        r.profiles.size(), flagged);
    const auto sum = calibration::CalibrationSummary::from_json(cal);
    const std::pair<const char*, const calibration::LawParameter*> law[] = {
        {"mu_c", &sum.mu_c}, {"b", &sum.b}, {"alpha", &sum.alpha}};
    for (const auto& [k, e] : law) {
      // A withheld error (calibration.json "error": null) is said in words, not printed as nan.
      const std::string err = std::isfinite(e->error) ? fmt::format("+- {:.2g}", e->error)
                                                      : std::string("(error not determined)");
      std::cout << fmt::format("  {:<5} = {:.6g} {}{}{}\n", k, e->value, err,
                               std::string(k) == "alpha" && opt.steps.fixed_alpha ? " (fixed)" : "",
                               e->method.empty()      ? ""
                               : e->method == "given" ? " (given: --rheology)"
                                                      : " (nonlinear; mu(I) fit: see mu_law_local_fit)");
    }
    std::cout << fmt::format(
        "  nu_linear    = {:.6g} +- {:.2g}  (from l_< and l_>: {} points below yield, {} above)\n",
        r.nu.value, r.nu.error, r.nu_fit.points_below, r.nu_fit.points_above);
    for (const auto* d : {&r.divergence_below, &r.divergence_above, &r.divergence_below_resolved,
                          &r.divergence_above_resolved})
      if (d->points >= 2)
        std::cout << fmt::format(
            "  l ~ |Y_b - 1|^p {} yield{}: p = {:.3g}{} from {} points (paper: -1/2)\n",
            d == &r.divergence_below || d == &r.divergence_below_resolved ? "below" : "above",
            d == &r.divergence_below_resolved || d == &r.divergence_above_resolved ? " (all resolved lengths)"
                                                                                   : "",
            d->exponent, d->points > 2 ? fmt::format(" +- {:.2g}", d->exponent_err) : std::string(" (exact)"),
            d->points);
    if (opt.nonlinear) {
      const auto& j = cal["nu_nonlinear"];
      auto v = [](const nlohmann::json& x) { return x.is_number() ? x.get<double>() : std::nan(""); };
      // Without an estimate the fit's last point and a nan error are no result: said in words once.
      const bool estimate = nl.converged && std::isfinite(v(j["error"]));
      if (estimate)
        std::cout << fmt::format(
            "  nu_nonlinear = {:.6g} +- {:.2g}  (whole profiles, fitted: {}; chi2/dof = {:.4g}/{}; "
            "converged)\n",
            v(j["value"]), v(j["error"]), fmt::join(nl.names, ", "), v(j["chi2"]), nl.dof);
      else
        std::cout << fmt::format("  nu_nonlinear: no estimate (whole profiles, fitted: {}): {}\n",
                                 fmt::join(nl.names, ", "), nl.message);
    }
    auto value = [](double x) { return std::isfinite(x) ? fmt::format("{:.4g}", x) : std::string("-"); };
    for (const auto& name : nu_estimator_names())
      for (const auto& e : sum.nu_estimates)
        if (e.name == name)
          std::cout << (std::isfinite(e.estimate.value)
                            ? fmt::format("  nu[{:<13}] = {} +- {}  ({} profiles)\n", name,
                                          value(e.estimate.value), value(e.estimate.error), e.n_profiles)
                            : fmt::format(
                                  "  nu[{:<13}]: no estimate ({} profiles; calibration.json nu_estimates)\n",
                                  name, e.n_profiles));
    if (std::isfinite(sum.nu.value))
      std::cout << fmt::format(
          "  nu           = {:.6g} +- {:.2g}  ({}; {})\n", sum.nu.value, sum.nu.error,
          sum.nu_estimator.empty() ? sum.nu_method : sum.nu_estimator,
          sum.nu_terms ? calibration::error_terms_text(*sum.nu_terms) : std::string("-"));
    else std::cout << "  nu           = none (--mu-only)\n";
    if (sum.ngf) {
      const calibration::NgfSummary& g = *sum.ngf;
      std::cout << fmt::format(
          "  NGF: A = {} +- {} ({}, {} profiles), mu_s = {} +- {}, b = {} +- {}\n", value(g.A.value),
          value(g.A.error), g.A_estimator.empty() ? std::string("sinh_lengths") : g.A_estimator, g.n_profiles,
          value(g.mu_s.value), value(g.mu_s.error), value(g.b.value), value(g.b.error));
      // A by every estimator (estimators/ngf_estimates.hpp), as nu's lines above.
      auto number = [&](const nlohmann::json& x) {
        return x.is_number() ? value(x.get<double>()) : std::string("-");
      };
      for (const auto& [name, e] : ngf_json["A_estimates"].items())
        std::cout << fmt::format("  A[{:<13}] = {} +- {} (mu(I) part {}; {} profiles)\n", name,
                                 number(e["value"]), number(e["error"]), number(e["error_law"]),
                                 e["n_profiles"].dump());
    }
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  return kExitOk;
}
}  // namespace

Subcommand add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Fit mu(I) = mu_c + b I^alpha and nu from shear-cell profiles (calibration.json, rheology.toml, "
      "plots).\n"
      "Each INPUT is an `nlrheo dem` run folder, a folder `nlrheo solve` wrote for a shear cell "
      "(profile.csv\n"
      "with its profile.meta.toml), or a profile file FILE with metadata FILE.meta.toml or STEM.meta.toml "
      "(keys "
      "tau,\n"
      "P_b, H, Delta; optional file, format = lammps|csv, z_column, velocity_column, velocity_error_column, "
      "z_center,\n"
      "tau_err, P_b_err, d, rho), or that metadata file. LAMMPS files are fix ave/chunk bin/1d output, "
      "averaged\n"
      "over their timesteps. Documentation files (.md, .txt, .png, .json ...) are skipped.\n"
      "Errors: with averaging blocks (a run's profiles_blocks.csv, LAMMPS timesteps) u is weighted by the\n"
      "block error of u minus the block's bulk mean (a drifting plug is not noise to fits blind to "
      "offsets),\n"
      "and each sinh fit gets a block bootstrap; l and gamma_dot_inf carry the larger error.\n"
      "nu: the linear estimate (sinh-fit lengths l(Y_b), nu_linear) and the non-local fit of the whole "
      "profiles\n"
      "(nu_nonlinear: the full law solved by nlrheo in each profile's measured P(z) and tau, local walls, "
      "bins\n"
      "within --wall-exclusion of the walls ignored, velocity offsets eliminated; unbiased by strong "
      "buffers).\n"
      "The top-level nu is the non-local one when it converged, else the linear one (nu.method says which).\n"
      "Metadata keys for the non-local fit: pressure_column (measured P per bin), P_w (analytic P(z) "
      "otherwise).");
  sub->add_option("inputs", args->inputs, "Profile inputs (run folders, profile files, metadata files)")
      ->required();
  auto* alpha = sub->add_option("--alpha", args->alpha, "Fix the exponent alpha (default: fitted)");
  sub->add_flag("--include-degenerate", args->include_degenerate,
                "Also use degenerate fits (l > H/2) and fits outside the linear regime (they stay flagged)");
  sub->add_option("--linear-window", args->linear_window_max,
                  "Largest linear-window measure of the bulk edge for a length to enter the nu fit")
      ->capture_default_str();
  sub->add_flag("--no-nonlinear", args->no_nonlinear,
                "Skip the non-local fit of the whole profiles (nu = nu_linear)");
  sub->add_flag("--all-flowing", args->all_flowing,
                "Every profile enters mu(I), none is set aside as below yield (uniform shear at imposed wall "
                "velocities flows at every stress)");
  sub->add_flag(
      "--mu-only", args->mu_only,
      "Fit mu(I) only, no nu (profiles without relaxation lengths, e.g. uniform shear with buffer.g = 0); "
      "no rheology.toml");
  sub->add_option("--nonlinear-fit", args->nonlinear_fit,
                  "Parameters of the non-local fit: all (mu_c, b, alpha unless --alpha, and nu; the default, "
                  "which recovers exact profiles) or nu (mu_c, b, alpha held at the sinh-fit mu(I) fit; the "
                  "default with --rheology)")
      ->check(CLI::IsMember({"nu", "all"}));
  sub->add_option(
         "--wall-exclusion", args->wall_exclusion,
         "Non-local fit: ignore bins within this distance (d) of the walls (wall slip, partial bins)")
      ->capture_default_str();
  sub->add_option(
         "--window-scan", args->window_scan,
         "Non-local fit repeated at these wall exclusions (d, comma-separated): calibration.json window_scan")
      ->delimiter(',');
  sub->add_flag("--analytic-pressure", args->analytic_pressure,
                "Non-local fit: use the analytic buffer P(z) (P_b, P_w) even where P(z) was measured");
  sub->add_option(
      "--rheology", args->rheology,
      "mu(I) given by this rheology.toml's [rheology] table (law = power; its nu only starts the fits), "
      "not fitted: nu from every estimator, from as few as one profile");
  sub->add_option("--bulk-margin", args->bulk_margin,
                  "bulk_creep estimator: the bulk edge at |z| = H/2 - this (d)")
      ->capture_default_str();
  sub->add_option("--creep-window", args->creep_window,
                  "bulk_creep estimator and local_rates/*.csv: width of the shear-rate windows (d)")
      ->capture_default_str();
  sub->add_option(
         "--creep-mu-c-scan", args->creep_mu_c_scan,
         "bulk_creep again with mu_c set to each of these values (comma-separated): at which yield point "
         "do the runs agree? (calibration.json nu_estimates.bulk_creep.mu_c_scan)")
      ->delimiter(',');
  sub->add_option(
         "--nu-estimator", args->nu_estimator,
         "The top-level nu (and rheology.toml's): auto (the first with a value of bulk_creep, whole_profile, "
         "sinh_lengths; docs/nu_estimators.md), "
         "sinh_lengths, bulk_creep or whole_profile; every estimator is in calibration.json nu_estimates")
      ->check(CLI::IsMember({"auto", "sinh_lengths", "bulk_creep", "whole_profile"}))
      ->capture_default_str();
  sub->add_option(
         "--model", args->model,
         "gradient (the I-gradient law), ngf (nonlocal granular fluidity: mu_s, b with alpha = 1, A "
         "by sinh_lengths, bulk_creep and whole_profile in calibration.json ngf.A_estimates, the sinh "
         "one in rheology.toml, which is NGF's) or both (rheology.toml and rheology_ngf.toml)")
      ->check(CLI::IsMember({"gradient", "ngf", "both"}))
      ->capture_default_str();
  auto* incline = sub->add_flag(
      "--incline", args->incline,
      "The inputs are DEM incline run folders: fit each model's stopping angle theta_stop(h) to their "
      "flowing/stopped brackets (gradient: mu_c, nu; NGF: mu_s, A) and write threshold_fit.json only");
  sub->add_option("--threshold-sigma", args->threshold_sigma,
                  "--incline: the Gaussian scatter of a layer's stopping angle about the law (degrees)")
      ->capture_default_str()
      ->needs(incline);
  // The shear-profile fits' options mean nothing to the stopping-angle fit: refused, not ignored.
  for (const char* name : {"--alpha", "--rheology", "--mu-only", "--model", "--nu-estimator", "--window-scan",
                           "--creep-mu-c-scan", "--nonlinear-fit", "--all-flowing", "--include-degenerate"})
    incline->excludes(sub->get_option(name));
  auto* joint = sub->add_flag(
      "--joint", args->joint,
      "The inputs are a buffered shear cell's runs (bulk creep): fit one law (gradient: mu_c, b, alpha, nu; "
      "NGF: mu_s, b, A) to them, --joint-uniform-shear's mu(I) points and --joint-incline's brackets "
      "together, "
      "and each set from the other two (leave-one-out); writes joint_fit.json and joint_fit.md only "
      "(docs/joint_fit.md)");
  joint->excludes(incline);
  sub->add_option(
         "--joint-uniform-shear", args->joint_uniform_shear,
         "--joint: a uniform-shear calibration.json (`calibrate --mu-only --all-flowing`): its mu(I) points")
      ->needs(joint);
  sub->add_option("--joint-incline", args->joint_incline,
                  "--joint: a threshold_fit.json (`calibrate --incline`): its brackets and sigma")
      ->needs(joint);
  sub->add_option(
         "--joint-start", args->joint_start,
         "--joint: a calibration.json whose law (mu_c, b, alpha, nu; ngf.mu_s, ngf.b, ngf.A) starts every "
         "fit and holds a parameter the fitted sets do not determine")
      ->needs(joint);
  for (const char* name :
       {"--alpha", "--rheology", "--mu-only", "--nu-estimator", "--window-scan", "--creep-mu-c-scan",
        "--nonlinear-fit", "--all-flowing", "--include-degenerate", "--threshold-sigma"})
    joint->excludes(sub->get_option(name));
  sub->add_option("-o,--out", args->out, "Output folder")->capture_default_str();
  sub->add_flag("--no-plot", args->no_plot, "Do not make the PNG plots");
  sub->add_flag("-q,--quiet", args->quiet, "Print nothing on success");
  return {sub, [args, alpha] { return run_calibrate_command(*args, alpha->count() > 0); }};
}

}  // namespace nlrheo::cli
