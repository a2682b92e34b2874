#pragma once
/// `nlrheo dem`: prepare (or load) a packing, shear it to steady state, average profiles. The
/// scene is the shear cell (shear_cell.hpp) or, with [scene] geometry = "incline", a layer down
/// a rough incline (incline.hpp), whose profiles.csv adds I and I_err and whose run.json adds
/// "geometry" and an "incline" section (flowing or stopped, flow rate, surface height, stress
/// ratio against tan theta).
///
/// Outputs in the run folder (created only after the scene is fully validated):
///   profiles.csv   z, phi, u_x, sigma_zz, sigma_xz, sigma_xx, Y, each with its standard error
///                  (block averages; see measure.hpp for the estimators)
///   profiles_blocks.csv  z and u_x of every averaging block (the data behind u_x, u_x_err):
///                  `calibrate` takes errors free of the plug's common-mode drift and a block
///                  bootstrap of the fitted lengths from it
///   run.json       resolved scene, seed, version, git revision, grains, dt, steps, transient,
///                  averaging window, wall stresses and velocities, particle-steps per second,
///                  and csv_files: what each CSV holds (the CSVs start with their header line;
///                  every column: docs/outputs.md#dem)
///   checkpoint.bin restart file (every run.checkpoint_every, on SIGINT/SIGTERM, and at the end)
///   final.data     the final packing as a LAMMPS data file
///   profiles.png   u_x, phi, sigma_zz and Y across the cell (a failed plot is only a warning)
///   walls.csv      only with measure.wall_series = true: t and the stresses on each wall and
///                  their z positions at every sample of the averaging window
/// An interrupted run leaves only checkpoint.bin (and the files of an earlier completed run
/// are removed first), so nothing half-done looks complete. `resume` continues from the
/// checkpoint with the identical trajectory, bit for bit (for any thread count).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace nlrheo::dem {

/// Where a job's stepping is, as reported to DemJobOptions::on_status.
struct DemProgress {
  std::uint64_t step = 0;       ///< steps done (from step 0 of the run)
  std::uint64_t total = 0;      ///< steps of the whole run
  double time = 0;              ///< simulated time, step * dt
  double steps_per_second = 0;  ///< stepping rate of this process (0 before any step)
  bool finished = false;        ///< the last report: stepping is over (completed or interrupted)
};

struct DemJobOptions {
  std::filesystem::path scene;         ///< scene file (not used with resume)
  std::vector<std::string> overrides;  ///< "section.key=value" (not allowed with resume)
  std::filesystem::path output;        ///< run folder; with resume, defaults to the resume folder
  std::filesystem::path resume;        ///< run folder holding checkpoint.bin
  int threads = 1;                     ///< >= 1; results do not depend on it
  bool progress = true;                ///< report to on_status (false: never call it)
  bool plot = true;                    ///< make profiles.png
  /// Called from the job's thread after every chunk of steps (at most 2000) with the steps done
  /// and the total: lets a caller running several jobs (`nlrheo pipeline`) show their progress.
  std::function<void(std::uint64_t done, std::uint64_t total)> on_progress;
  /// Called from the job's thread after every chunk of steps, and once with finished = true
  /// when stepping ends (the CLI's progress line). The library itself prints nothing.
  std::function<void(const DemProgress&)> on_status;
  /// Called with each warning of the run (one line, without a prefix), as it arises; run.json
  /// records them too (geometry_warning, plot_warning).
  std::function<void(const std::string&)> on_warning;
  /// For tests: act as if a SIGINT arrived once this many steps (counted from step 0 of the
  /// run) are done. 0 = never.
  std::uint64_t interrupt_at_step = 0;
};

struct DemJobResult {
  bool completed = false;  ///< false: interrupted, checkpoint written
  int signal = 0;          ///< the signal that interrupted it (SIGINT/SIGTERM), 0 otherwise
  std::uint64_t steps_done = 0;
  nlohmann::json summary;  ///< run.json content (completed runs)
};

/// Runs the job. InputError for a bad scene or option (nothing written), NumericalError if the
/// state becomes non-finite, ExternalError for I/O failures.
DemJobResult run_dem_job(const DemJobOptions& options);

}  // namespace nlrheo::dem
