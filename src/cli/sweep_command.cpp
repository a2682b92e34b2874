// `nlrheo sweep SCENE --param KEY --from A --to B --steps N` (or --values a,b,c): one solve per
// value with continuation, one row each in sweep.csv, a summary in sweep.json, and sweep.png.
// Two --param keys (each with its --from/--to/--steps): sweep_grid.cpp; a 2D scene: sweep_2d.cpp
// driving sweep_flow2d.cpp (split_bottom, channel) or sweep_field2d.cpp (docs/sweeps.md).
//
// Every value's scene is read like a scene of its own (the file plus --set plus param=value),
// so a value outside a key's range is the same exit-2 error as in a scene file, reported
// before any output is written (all values are validated first).
#include <cmath>
#include <filesystem>
#include <iostream>

#include <unistd.h>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/app/outputs.hpp"
#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/sweep.hpp"
#include "process_pool.hpp"
#include "sweep_common.hpp"

namespace nlrheo::cli {

namespace {
int run_sweep_command(const SweepArgs& a) {
  check_jobs(a.jobs);
  const SceneSource src = scene_source(a.scene);
  if (a.params.size() > 2)
    throw InputError(fmt::format("--param: at most two keys (got {})", a.params.size()));
  if (a.params.size() == 2 && !a.values.empty())
    throw InputError("--values: one --param only; give each of two keys --from, --to and --steps");
  if (a.values.empty() && (a.from.size() != a.params.size() || a.to.size() != a.params.size() ||
                           a.steps.size() != a.params.size()))
    throw InputError(
        fmt::format("--param: each key needs one --from, --to and --steps (got {} keys, {} "
                    "--from, {} --to, {} --steps)",
                    a.params.size(), a.from.size(), a.to.size(), a.steps.size()));
  if (a.params.size() == 2) return run_grid_sweep(a, src);
  const std::string& param = a.params.front();
  std::vector<double> values =
      a.values.empty() ? range_values(a.from[0], a.to[0], a.steps[0], a.log_spacing) : a.values;
  const std::string geometry = scene_geometry(src, a.sets);
  if (is_flow2d_geometry(geometry)) return run_flow2d_sweep(a, src, values);
  if (geometry == "field2d") return run_field2d_sweep(a, src, values);
  if (a.jobs > 1)
    throw InputError(
        fmt::format("--jobs = {}: a one-key sweep continues each value from the last and runs "
                    "in one process (--jobs is for two keys and the coupled flows)",
                    a.jobs));
  nlohmann::json resolved;
  auto read_at = [&](double v) {
    ParamReader r = reader_at(src, a.sets, {{param, v}});
    Scene scene = read_scene(r);
    r.finish();
    if (resolved.is_null()) resolved = r.resolved();
    return scene;
  };
  // Validate every value before any work or output; the scenes read here are the sweep's
  // (reading a scene costs about as much as a warm-started solve at n ~ 200). Only the
  // intermediate values of step halving are read again.
  std::vector<std::pair<double, Scene>> read;
  read.reserve(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    try {
      read.emplace_back(values[k], read_at(values[k]));
    } catch (const InputError& e) {
      // One value of many: say which, unless the message already names --param's own value.
      const std::string what = e.what();
      if (values.size() == 1 || what.find("--param") != std::string::npos) throw;
      throw InputError(
          fmt::format("at {} = {} (value {} of {}): {}", param, values[k], k + 1, values.size(), what));
    }
  }
  io::check_output_folder(a.out);  // before the sweep's work: -o naming a file is bad input
  if (!read.empty()) app::check_sweep_memory("--param", values.size(), solve1d_bytes(read.front().second.n));
  std::size_t next = 0;  // the sweep asks for the values in order
  auto scene_at = [&](double v) {
    if (next < read.size() && read[next].first == v) return read[next++].second;
    for (const auto& [value, scene] : read)
      if (value == v) return scene;
    return read_at(v);
  };

  const bool tty = ::isatty(STDERR_FILENO) && !a.quiet;
  SweepOptions opt;
  if (a.no_fit) opt.analysis = SweepAnalysis::NoFit;
  opt.warm_fit = a.warm_fit;
  opt.progress = [&](std::size_t done, std::size_t total, const SweepRow& row) {
    if (tty)
      std::cerr << fmt::format("\r  sweep {:4d}/{:<4d} {} = {:<12.6g} {:<10}", done, total, param, row.value,
                               row.status)
                << std::flush;
  };
  const SweepResult r = run_sweep(param, values, scene_at, opt);
  if (tty) std::cerr << "\n";

  const std::filesystem::path out(a.out);
  std::vector<std::string> warnings;
  const nlohmann::json summary = app::sweep_summary(r, values.size(), resolved);
  app::write_sweep(out, r, summary, !a.no_plot, warnings);
  for (const auto& w : warnings) warn(w);
  const auto& rows = summary.at("rows");
  const int failed = rows.at("failed"), flowing = rows.at("flowing"), stat = rows.at("static"),
            transitions = rows.at("transition");
  if (!a.quiet) {
    std::cout << fmt::format(
        "{} values of {} in {:.3f} s ({} solves): {} flowing, {} static, {} failed, {} transitions\n",
        values.size(), param, r.seconds, r.solves, flowing, stat, failed, transitions);
    std::cout << fmt::format(
        "  of which the per-row analysis {:.3f} s: the sinh fit (ell_fit .. fit_degenerate) {:.3f} s{}, the "
        "other columns {:.3f} s\n",
        r.analysis_seconds, r.fit_seconds, a.no_fit ? " (skipped: --no-fit)" : ", --no-fit skips it",
        r.analysis_seconds - r.fit_seconds);
    if (std::isfinite(r.exponent_below) || std::isfinite(r.exponent_above))
      std::cout << fmt::format(
          "  divergence exponent of the fitted ell: below yield {:.4f} ({} points), above {:.4f} ({} "
          "points); linear theory -1/2\n",
          r.exponent_below, r.exponent_points_below, r.exponent_above, r.exponent_points_above);
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  if (failed > 0)
    throw SolverError(
        fmt::format("{} of {} values failed (see {})", failed, values.size(), (out / "sweep.csv").string()));
  return kExitOk;
}
}  // namespace

Subcommand add_sweep_command(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* sub = app.add_subcommand(
      "sweep", "Sweep one or two scene keys with continuation (sweep.csv, sweep.json, sweep.png)");
  sub->add_option("scene", args->scene, "Scene file (TOML); without one, the embedded default");
  sub->add_option("--param", args->params,
                  "The numeric scene key to vary, e.g. cell.Y_b, rheology.nu, incline.h; twice for a map "
                  "(the first the rows, the second continued within each row)")
      ->required()
      ->allow_extra_args(false);
  auto* from =
      sub->add_option("--from", args->from, "First value (one per --param)")->allow_extra_args(false);
  auto* to = sub->add_option("--to", args->to, "Last value (one per --param)")->allow_extra_args(false);
  auto* steps =
      sub->add_option("--steps", args->steps, "Number of values from --from to --to (one per --param)")
          ->allow_extra_args(false);
  auto* values =
      sub->add_option("--values", args->values, "Explicit values (comma separated)")->delimiter(',');
  from->needs(to)->needs(steps)->excludes(values);
  values->excludes(steps);
  sub->add_flag("--log", args->log_spacing, "Geometric spacing between --from and --to");
  sub->add_option("--set", args->sets, "Override a scene key: section.key=value (repeatable)")
      ->allow_extra_args(false);
  sub->add_option("-o,--out", args->out, "Output folder")->capture_default_str();
  sub->add_flag("--no-plot", args->no_plot, "Do not make sweep.png");
  sub->add_flag("--no-fit", args->no_fit,
                "Skip the sinh fit of each row (its columns ell_fit .. fit_degenerate stay blank; the "
                "analysis's only costly part)");
  sub->add_flag(
      "--warm-fit", args->warm_fit,
      "Start each row's sinh fit from the previous row's (~7 % less fit time at n = 201; the fit columns "
      "then differ from `nlrheo solve`'s in the 8th digit)");
  sub->add_option(
         "-j,--jobs", args->jobs,
         "Processes for the rows of a two-key sweep (the table identical to --jobs 1's) or the values "
         "of a coupled-flow sweep (then each from the built-in guess, not the last value)")
      ->capture_default_str();
  sub->add_flag("-q,--quiet", args->quiet, "Print nothing on success");
  return {sub, [args] { return run_sweep_command(*args); }};
}

}  // namespace nlrheo::cli
