// `nlrheo pipeline [CAMPAIGN] -o OUT [--jobs N]`: DEM -> calibrate -> predict -> report for a
// campaign (include/nlrheo/pipeline/pipeline.hpp); without CAMPAIGN the embedded default
// (data/campaigns/default.toml), a few minutes on 2 cores.
//
// Sample runs:
//   nlrheo pipeline -o pipeline/
//   nlrheo pipeline data/campaigns/paper.toml -o campaign/ --jobs 2
//   nlrheo pipeline data/campaigns/paper.toml -o campaign/ --plan   # writes campaign/jobs.txt
//   parallel -j 2 < campaign/jobs.txt && nlrheo pipeline data/campaigns/paper.toml -o campaign/
// Interrupted (Ctrl-C): every running DEM job checkpoints; the same command continues.
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/pipeline/pipeline.hpp"

namespace nlrheo::cli {

Subcommand add_pipeline_command(CLI::App& app) {
  auto campaign = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("pipeline");
  auto jobs = std::make_shared<int>(0);
  auto no_plot = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  auto every = std::make_shared<double>(30);
  auto plan = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand(
      "pipeline",
      "Run a calibration campaign end to end: DEM runs of the shear cell, calibration of mu(I) and nu,\n"
      "the continuum prediction of every DEM profile, report.md with plots. Without CAMPAIGN: the embedded\n"
      "default campaign (frictional grains, five Y_b, a few minutes on 2 cores). Re-running the same "
      "command\n"
      "reuses completed runs and resumes interrupted ones.");
  sub->add_option("campaign", *campaign, "Campaign file (TOML; see data/campaigns/paper.toml)");
  sub->add_option("-o,--out", *out, "Output folder")->capture_default_str();
  sub->add_option("-j,--jobs", *jobs, "DEM runs at once (default: hardware threads)")
      ->check(CLI::Range(0, 256));
  sub->add_option("--progress-every", *every, "Seconds between progress lines")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_flag(
      "--plan", *plan,
      "Run nothing: write OUT/jobs.txt, one self-contained `nlrheo dem ...` command per run still to do "
      "(for GNU parallel, a Slurm array, ...); the same command without --plan then reuses the finished "
      "runs and calibrates");
  sub->add_flag("--no-plot", *no_plot, "Do not make the PNG plots");
  sub->add_flag("-q,--quiet", *quiet, "Print nothing but warnings and errors");
  return {sub, [=]() -> int {
            pipeline::PipelineOptions o;
            o.campaign =
                campaign->empty() ? pipeline::default_campaign() : pipeline::read_campaign_file(*campaign);
            o.out = *out;
            o.jobs = *jobs;
            o.plot = !*no_plot;
            o.log = *quiet ? nullptr : &std::cerr;
            o.progress_every = *every;
            o.plan_only = *plan;
            // The job lines call this very binary, by absolute path (Linux: /proc/self/exe).
            std::error_code ec;
            const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
            o.program = ec ? std::string("nlrheo") : self.string();
            const auto r = pipeline::run_pipeline(o);
            if (!r.completed) {
              std::cerr << fmt::format(
                  "nlrheo: pipeline interrupted; checkpoints written. Continue with the same command"
                  " (nlrheo pipeline {}-o {})\n",
                  campaign->empty() ? "" : *campaign + " ", *out);
              return 128 + r.signal;
            }
            return kExitOk;
          }};
}

}  // namespace nlrheo::cli
