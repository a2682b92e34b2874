#pragma once
/// `nlrheo pipeline`: DEM -> calibrate -> predict -> report, for a campaign (campaign_file.hpp).
///
/// Stages, in this order, each reading only what the previous one wrote:
///   1. plan      every run's scene is resolved (base scene + merged overrides) and validated
///                before anything is written; a run folder that already holds a completed run
///                of the same resolved scene is reused, one with a checkpoint is resumed, one
///                that holds a different scene is an InputError (nothing is overwritten).
///   2. dem       the pending runs, `jobs` at a time (each single-threaded: runs are
///                independent, so parallelism over runs scales best). SIGINT/SIGTERM: every
///                running job checkpoints, no new run starts, and the result says so; running
///                the same command again continues where it stopped.
///   3. calibrate per group with calibrate = true: nlrheo calibrate's fits on the group's runs.
///   4. predict   every run of a calibrated group solved with the calibrated continuum model,
///                the run's measured P(z) and tau (estimators/profile_model.hpp).
///   5. report    report.md, pipeline.json and the plots.
///
/// Output folder:
///   campaign.toml                 the campaign as read
///   jobs.txt                      plan_only: one `nlrheo dem ...` command per run still to do
///   report.md, pipeline.json      the summary (human / machine)
///   <group>/scene.toml            the group's base DEM scene
///   <group>/<run>/                the DEM run folder (profiles.csv, run.json, ...; dem/job.hpp)
///   <group>/calibration/          calibration.json, rheology.toml, plots
///   <group>/predictions/          <run>.csv (model profile at the data points), predictions.png
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/pipeline/campaign_file.hpp"

namespace nlrheo::pipeline {

struct PipelineOptions {
  Campaign campaign;
  std::filesystem::path out;
  int jobs = 0;  ///< DEM runs at once; 0: the number of hardware threads
  bool plot = true;
  std::ostream* log = nullptr;  ///< progress and stage lines; nullptr: quiet
  double progress_every = 30;   ///< seconds between progress lines while DEM runs
  /// Plan only: write OUT/jobs.txt, one self-contained `PROGRAM dem ...` command per run still to
  /// do (a pending run: its scene, overrides and folder; an interrupted one: `--resume`), and run
  /// nothing. Any scheduler can run the lines anywhere the binary is (each writes only its own
  /// run folder); a later run_pipeline on the same OUT reuses the finished runs.
  bool plan_only = false;
  std::string program = "nlrheo";  ///< the binary the job lines call (an absolute path is safest)
};

struct PipelineResult {
  bool completed = false;  ///< false: interrupted during the DEM stage (checkpoints written)
  int signal = 0;
  int runs_total = 0, runs_reused = 0, runs_done = 0;
  int runs_planned = 0;    ///< plan_only: lines written to jobs.txt
  nlohmann::json summary;  ///< pipeline.json
};

/// InputError for a bad campaign or a run folder holding another scene (nothing written),
/// NumericalError if a DEM run or a fit fails numerically.
PipelineResult run_pipeline(const PipelineOptions& options);

}  // namespace nlrheo::pipeline
