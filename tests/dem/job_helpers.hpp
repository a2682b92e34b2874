#pragma once
// Helpers for tests that run the shear cell through the job (run_dem_job) on the tiny scene.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem::testing {

namespace fs = std::filesystem;

inline const fs::path kTiny = fs::path(NLRHEO_SOURCE_DIR) / "data/scenes/dem_tiny.toml";

inline fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("nlrheo_test_dem_" + name);
  fs::remove_all(d);
  return d;
}

// A quiet job (no progress, no plot) of `scene` into `out`.
inline DemJobOptions job(const fs::path& scene, const fs::path& out, std::vector<std::string> sets = {}) {
  DemJobOptions o;
  o.scene = scene;
  o.output = out;
  o.overrides = std::move(sets);
  o.progress = false;
  o.plot = false;
  return o;
}

inline DemJobOptions tiny(const fs::path& out, std::vector<std::string> sets = {}) {
  return job(kTiny, out, std::move(sets));
}

// Two states hold the same grains, bit for bit (positions, velocities, spins).
inline void expect_same_grains(const State& a, const State& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t p = 0; p < a.size(); ++p) {
    ASSERT_EQ(a.x[p], b.x[p]) << p;
    ASSERT_EQ(a.z[p], b.z[p]) << p;
    ASSERT_EQ(a.vx[p], b.vx[p]) << p;
    ASSERT_EQ(a.w[p], b.w[p]) << p;
  }
}

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// The tiny scene with one line replaced (to remove a key that an override cannot remove).
inline fs::path tiny_variant(const std::string& name, const std::string& from, const std::string& to) {
  const fs::path dir = fresh_dir(name + "_scene");
  fs::create_directories(dir);
  std::string text = slurp(kTiny);
  const auto pos = text.find(from);
  if (pos == std::string::npos) throw std::runtime_error("tiny scene has no '" + from + "'");
  text.replace(pos, from.size(), to);
  io::write_file_atomic(dir / "scene.toml", text);
  return dir / "scene.toml";
}

// Reading the tiny scene with these overrides must fail with an InputError naming `key`.
inline void expect_scene_error(const std::vector<std::string>& sets, const std::string& key) {
  ParamReader p = ParamReader::from_file(kTiny);
  for (const auto& kv : sets) p.apply_override(kv);
  try {
    (void)read_shear_cell_scene(p, kTiny.parent_path());
    ADD_FAILURE() << "accepted " << sets.back();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

}  // namespace nlrheo::dem::testing
