#pragma once
// What a DEM job (job.cpp) writes at the end of a completed run: the profile tables
// (profiles.csv, profiles_blocks.csv), the wall series (walls.csv) and the summary that becomes
// run.json. Formats: nlrheo/dem/job.hpp.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "job_schedule.hpp"
#include "nlrheo/dem/measure.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem::detail {

// Mean surface heights of the two walls: row walls, the wall-grain centres -+ radii; amorphous
// walls, the same over the grains exposed to the cell (walls.hpp). Also where the averaging
// slabs begin.
struct WallSurfaces {
  double bottom, top;
};
WallSurfaces wall_surfaces(const State& st, bool amorphous);

// What a geometry other than the shear cell puts into profiles.csv: its description (run.json's
// csv_files, instead of the shear cell's) and columns after the shear cell's.
struct ProfileExtras {
  std::string description;
  std::vector<std::pair<std::string, std::vector<double>>> columns;
};

// profiles.csv and profiles_blocks.csv; returns what each holds ({file: text}: run.json's
// csv_files, since a CSV starts with its header line, docs/outputs.md).
nlohmann::json write_profile_tables(const std::filesystem::path& out, const ProfileAccumulator& acc,
                                    const Profiles& pr, const ShearCellScene& sc, const JobSchedule& plan,
                                    const ProfileExtras* extras = nullptr);
// walls.csv (only when the accumulator kept the wall series); returns its description ("" when
// not written).
std::string write_wall_series(const std::filesystem::path& out, const ProfileAccumulator& acc, double dt);

// What run.json records of a completed run besides the scene.
struct RunFacts {
  const ShearCellScene& sc;
  const std::string& scene_name;
  const std::vector<std::string>& overrides;
  nlohmann::json resolved_scene;
  const JobSchedule& plan;
  const System& sys;
  const ProfileAccumulator& acc;
  const Profiles& pr;
  bool resumed;
  std::uint64_t start_step;
  double loop_seconds;       // stepping time of this process
  std::uint64_t loop_steps;  // steps of this process
};

// run.json's content; a warning it records (geometry_warning) is also passed to warn.
nlohmann::json run_summary(const RunFacts& f, const std::function<void(const std::string&)>& warn);

}  // namespace nlrheo::dem::detail
