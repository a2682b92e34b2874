// `nlrheo dem`: the built-in 2D DEM of the paper's shear cell. The job itself lives in the
// library (nlrheo/dem/job.hpp); this file maps options and exit codes and prints what the job
// reports: its progress line (on a terminal) and its warnings.
//
// Sample runs:
//   nlrheo dem data/scenes/dem_shear_cell_frictional.toml -o run/
//   nlrheo dem data/scenes/dem_tiny.toml --set walls.U_w=0.2 --threads 2 -o tiny/
//   nlrheo dem data/scenes/dem_incline.toml --set incline.theta=18 -o incline/
//   nlrheo dem --resume run/
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include <unistd.h>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/dem/job.hpp"

namespace nlrheo::cli {

namespace {

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

// The progress line on stderr, redrawn in place at most twice a second (and at the last step),
// and ended by a newline when stepping ends.
struct ProgressLine {
  std::chrono::steady_clock::time_point last_print = std::chrono::steady_clock::now();

  void operator()(const dem::DemProgress& p) {
    if (p.finished) {
      std::fputs("\n", stderr);
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_print).count() > 0.5 || p.step == p.total) {
      last_print = now;
      const double rate = p.steps_per_second;
      const double eta = rate > 0 ? static_cast<double>(p.total - p.step) / rate : -1;
      std::fprintf(stderr, "\r[dem] %5.1f%%  t = %.5g  %.0f steps/s  ETA %s   ",
                   100.0 * static_cast<double>(p.step) / static_cast<double>(p.total), p.time, rate,
                   format_duration(eta).c_str());
      std::fflush(stderr);
    }
  }
};

}  // namespace

Subcommand add_dem_command(CLI::App& app) {
  auto opt = std::make_shared<dem::DemJobOptions>();
  auto scene = std::make_shared<std::string>();
  auto output = std::make_shared<std::string>();
  auto resume = std::make_shared<std::string>();
  auto no_plot = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand(
      "dem",
      "2D DEM of the shear cell (or, with [scene] geometry = \"incline\", of a layer down a rough "
      "incline): prepare a packing, run it to steady state, write time-averaged profiles "
      "(profiles.csv), metadata (run.json), checkpoints and a plot");
  sub->add_option("scene", *scene, "DEM scene file (TOML); not needed with --resume");
  sub->add_option("-o,--output", *output, "run folder (default with --resume: the resumed folder)");
  sub->add_option("--set", opt->overrides, "override a scene key, e.g. --set dem.N=500 (repeatable)")
      ->allow_extra_args(false);
  sub->add_option("--resume", *resume, "continue the run in this folder from its checkpoint.bin");
  opt->threads = 1;
  sub->add_option("--threads", opt->threads, "threads for the stepping loop (results do not depend on it)")
      ->check(CLI::Range(1, 256));
  sub->add_flag("--no-plot", *no_plot, "do not make profiles.png");
  sub->add_flag("-q,--quiet", *quiet, "no progress line");
  Subcommand c;
  c.app = sub;
  c.run = [=]() -> int {
    opt->scene = *scene;
    opt->output = *output;
    opt->resume = *resume;
    opt->plot = !*no_plot;
    opt->progress = !*quiet && ::isatty(STDERR_FILENO) == 1;
    if (opt->progress) opt->on_status = ProgressLine{};
    opt->on_warning = [](const std::string& why) {
      std::fprintf(stderr, "nlrheo: warning: %s\n", why.c_str());
    };
    const auto r = dem::run_dem_job(*opt);
    if (!r.completed) {
      const std::string dir = opt->output.empty() ? opt->resume.string() : opt->output.string();
      std::cerr << "nlrheo: interrupted at step " << r.steps_done << "; checkpoint written, continue with "
                << "`nlrheo dem --resume " << dir << "`\n";
      return 128 + r.signal;
    }
    std::cerr << "nlrheo: dem done: " << r.steps_done << " steps, results in "
              << (opt->output.empty() ? opt->resume.string() : opt->output.string()) << "\n";
    return 0;
  };
  return c;
}

}  // namespace nlrheo::cli
