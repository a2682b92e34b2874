// DEM restart files (src/dem/checkpoint.cpp): every field comes back bit for bit, and a damaged
// file is an InputError naming it, however it is cut or whatever a length field says.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "job_helpers.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem {
namespace {

using testing::slurp;

// A scratch file, in a folder made afresh for this test process.
std::filesystem::path scratch(const std::string& name) {
  static const std::filesystem::path dir = [] {
    const auto d = testing::fresh_dir("checkpoint_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir / name;
}

// Three grains (one free, one per wall), every field set to a value of its own.
Checkpoint sample() {
  Checkpoint c;
  c.version = "v";
  c.scene_text = "t";
  c.scene_name = "n";
  c.scene_dir = "d";
  c.overrides = {"cell.H=20", "dem.n_c=40"};
  State& s = c.state;
  s.Lx = 12.5, s.Lz = 0.25;
  double v = 0.5;
  for (auto* field : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.r, &s.x_ref, &s.z_ref})
    *field = {v += 1.25, v += 1.25, v += 1.25};
  s.type = {GrainType::kFree, GrainType::kBottomWall, GrainType::kTopWall};
  s.n_free = s.n_bottom = s.n_top = 1;
  s.bottom_vx = -1, s.top_vx = 1, s.top_vz = 0.125, s.top_dz = -0.0625;
  s.history = {{0, 2, 3.5e-3}};
  s.step = 123456789;
  s.forces_valid = true;
  s.sum_top_fz = 7, s.sum_top_fx = -3, s.sum_bottom_fx = 3, s.sum_steps = 99;
  c.transient_steps = 1000, c.total_steps = 5000, c.sample_steps = 10;
  c.averaging = true;
  c.accumulator = {1, 2, 3, 4};
  c.wall_seconds = 42.5;
  return c;
}

void expect_same(const Checkpoint& a, const Checkpoint& b) {
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.scene_text, b.scene_text);
  EXPECT_EQ(a.scene_name, b.scene_name);
  EXPECT_EQ(a.scene_dir, b.scene_dir);
  EXPECT_EQ(a.overrides, b.overrides);
  const State &s = a.state, &t = b.state;
  EXPECT_EQ(s.Lx, t.Lx);
  EXPECT_EQ(s.Lz, t.Lz);
  EXPECT_EQ(s.x, t.x);
  EXPECT_EQ(s.z, t.z);
  EXPECT_EQ(s.vx, t.vx);
  EXPECT_EQ(s.vz, t.vz);
  EXPECT_EQ(s.w, t.w);
  EXPECT_EQ(s.fx, t.fx);
  EXPECT_EQ(s.fz, t.fz);
  EXPECT_EQ(s.tq, t.tq);
  EXPECT_EQ(s.r, t.r);
  EXPECT_EQ(s.x_ref, t.x_ref);
  EXPECT_EQ(s.z_ref, t.z_ref);
  EXPECT_EQ(s.type, t.type);
  EXPECT_EQ(s.n_free, t.n_free);
  EXPECT_EQ(s.n_bottom, t.n_bottom);
  EXPECT_EQ(s.n_top, t.n_top);
  EXPECT_EQ(s.bottom_vx, t.bottom_vx);
  EXPECT_EQ(s.top_vx, t.top_vx);
  EXPECT_EQ(s.top_vz, t.top_vz);
  EXPECT_EQ(s.top_dz, t.top_dz);
  ASSERT_EQ(s.history.size(), t.history.size());
  EXPECT_EQ(std::memcmp(s.history.data(), t.history.data(), s.history.size() * sizeof(State::History)), 0);
  EXPECT_EQ(s.step, t.step);
  EXPECT_EQ(s.forces_valid, t.forces_valid);
  EXPECT_EQ(s.sum_top_fz, t.sum_top_fz);
  EXPECT_EQ(s.sum_top_fx, t.sum_top_fx);
  EXPECT_EQ(s.sum_bottom_fx, t.sum_bottom_fx);
  EXPECT_EQ(s.sum_steps, t.sum_steps);
  EXPECT_EQ(a.transient_steps, b.transient_steps);
  EXPECT_EQ(a.total_steps, b.total_steps);
  EXPECT_EQ(a.sample_steps, b.sample_steps);
  EXPECT_EQ(a.averaging, b.averaging);
  EXPECT_EQ(a.accumulator, b.accumulator);
  EXPECT_EQ(a.wall_seconds, b.wall_seconds);
  EXPECT_EQ(a.geometry_state, b.geometry_state);
}

TEST(Checkpoint, EveryFieldComesBackBitForBit) {
  const Checkpoint c = sample();
  write_checkpoint(scratch("shear.bin"), c);
  expect_same(read_checkpoint(scratch("shear.bin")), c);
  Checkpoint g = c;  // a geometry that keeps a state of its own (the incline's monitor)
  g.geometry_state = {0.5, -2, 1e300};
  write_checkpoint(scratch("incline.bin"), g);
  expect_same(read_checkpoint(scratch("incline.bin")), g);
  // The shear cell's file ends at wall_seconds, exactly as the incline's before its own state.
  const std::string a = slurp(scratch("shear.bin")), b = slurp(scratch("incline.bin"));
  EXPECT_EQ(b.substr(0, a.size()), a);
  EXPECT_EQ(b.size(), a.size() + 8 + 3 * sizeof(double));
}

TEST(Checkpoint, ACutFileIsAnInputErrorWhereverItIsCut) {
  write_checkpoint(scratch("whole.bin"), sample());
  const std::string whole = slurp(scratch("whole.bin"));
  for (std::size_t n = 0; n < whole.size(); ++n) {
    io::write_file_atomic(scratch("cut.bin"), whole.substr(0, n));
    EXPECT_THROW((void)read_checkpoint(scratch("cut.bin")), InputError) << "cut after " << n << " bytes";
  }
}

// The count of --set overrides stands early in the file: a corrupt one, small or huge, is an
// InputError. (The reader refuses a count above an eighth of the bytes left before it makes room
// for the strings, each at least its 8-byte length, so a large damaged file cannot end in an
// allocation failure either; this test's file is too small to tell that apart.)
TEST(Checkpoint, ACorruptCountIsAnInputError) {
  write_checkpoint(scratch("whole.bin"), sample());
  const std::string whole = slurp(scratch("whole.bin"));
  // Magic (16 bytes), format (4), then four strings of one character (8 + 1 each).
  const std::size_t at = 16 + 4 + 4 * 9;
  std::uint64_t count = 0;
  std::memcpy(&count, whole.data() + at, sizeof count);
  ASSERT_EQ(count, 2u);
  for (std::uint64_t bad : {std::uint64_t{3}, std::uint64_t((whole.size() - at) / 4),
                            std::uint64_t(whole.size()), std::uint64_t{1} << 62}) {
    std::string broken = whole;
    std::memcpy(broken.data() + at, &bad, sizeof bad);
    io::write_file_atomic(scratch("broken.bin"), broken);
    try {
      (void)read_checkpoint(scratch("broken.bin"));
      ADD_FAILURE() << "count " << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("truncated or corrupt"), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "count " << bad << ": " << e.what();
    }
  }
}

}  // namespace
}  // namespace nlrheo::dem
