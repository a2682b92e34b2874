#pragma once
/// Restart files of a DEM job: everything needed to continue bit for bit.
///
/// One binary file (native byte order, format version in the header), written atomically
/// (temporary file + fsync + rename): the scene text and its --set overrides (so a resumed run
/// re-validates the same scene), the dynamical State (positions, velocities, forces, wall state,
/// neighbour-list reference positions, tangential springs), the job schedule and the partial
/// averages. A checkpoint is only meaningful for the program version that wrote it; the version
/// is stored and checked.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

struct Checkpoint {
  std::string version;                 ///< nlrheo version that wrote it
  std::string scene_text, scene_name;  ///< the TOML text and its file name (for messages)
  std::string scene_dir;               ///< folder of the scene file (relative paths)
  std::vector<std::string> overrides;  ///< --set assignments, in order
  State state;
  std::uint64_t transient_steps = 0, total_steps = 0, sample_steps = 1;
  bool averaging = false;           ///< accumulator started
  std::vector<double> accumulator;  ///< ProfileAccumulator::serialize()
  double wall_seconds = 0;          ///< time spent stepping before this checkpoint
  /// What a geometry keeps besides the profiles (the incline's InclineMonitor::serialize());
  /// empty for the shear cell, whose files then end at wall_seconds as before.
  std::vector<double> geometry_state;
};

/// File name inside a run folder.
inline constexpr const char* kCheckpointFile = "checkpoint.bin";

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c);
/// InputError naming the file when it is missing, truncated or of another format version.
Checkpoint read_checkpoint(const std::filesystem::path& path);

}  // namespace nlrheo::dem
