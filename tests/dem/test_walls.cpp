// Amorphous rough walls (walls.construction = "amorphous", walls.hpp) and the wall-stress time
// series (measure.wall_series, walls.csv): construction, roughness, overlaps, resume, refusals.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/dem/lammps_data.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/walls.hpp"
#include "nlrheo/io/output.hpp"

#include "job_helpers.hpp"

namespace nlrheo::dem {
namespace {

namespace fs = std::filesystem;
using namespace testing;  // the tiny cell and its helpers (helpers.hpp, job_helpers.hpp)

ShearCellScene tiny_scene(const std::vector<std::string>& sets) {
  ParamReader p = ParamReader::from_file(kTiny);
  for (const auto& s : sets) p.apply_override(s);
  return read_shear_cell_scene(p, kTiny.parent_path());
}

// Largest overlap r_a + r_b - distance over pairs (a in [a0, a1), b in [b0, b1), a != b).
double max_overlap(const State& s, std::size_t a0, std::size_t a1, std::size_t b0, std::size_t b1) {
  double worst = -1e9;
  for (std::size_t a = a0; a < a1; ++a)
    for (std::size_t b = b0; b < b1; ++b) {
      if (a == b) continue;
      double dx = s.x[a] - s.x[b];
      dx -= s.Lx * std::round(dx / s.Lx);
      worst = std::max(worst, s.r[a] + s.r[b] - std::hypot(dx, s.z[a] - s.z[b]));
    }
  return worst;
}

WallSlab slab_of(const State& s, GrainType wall) {
  WallSlab w;
  for (std::size_t p = s.n_free; p < s.size(); ++p)
    if (s.type[p] == wall) {
      w.x.push_back(s.x[p]);
      w.z.push_back(s.z[p]);
      w.r.push_back(s.r[p]);
    }
  return w;
}

// 600 free grains at H = 10, Delta = 2: L_x ~ 42 d, so the walls hold ~100 grains each.
const std::vector<std::string> kWide{"dem.N=600", "walls.construction=amorphous"};

TEST(AmorphousWalls, GrainCountOverlapsAndNoPassage) {
  const ShearCellScene sc = tiny_scene(kWide);
  const State s = prepare_packing(sc);
  ASSERT_EQ(s.n_free, 600u);
  // A slab of centres t thick holds t L_x phi / <a> grains; the packing it is cut from is at
  // phi ~ 0.78-0.83 (sheared frictional disks at rest under P_w), so within 12 % of kPhiEstimate.
  const double expected = sc.amorphous_thickness * s.Lx * kPhiEstimate / mean_grain_area(sc.polydispersity);
  for (std::size_t n : {s.n_bottom, s.n_top}) {
    EXPECT_NEAR(static_cast<double>(n) / expected, 1.0, 0.12) << n << " wall grains, expected ~" << expected;
  }
  const std::size_t f = s.n_free, b = f + s.n_bottom, e = s.size();
  // Glued grains keep the packing's elastic overlaps, ~P/k_n = 1e-4 d: far below 2e-3 d.
  EXPECT_LT(max_overlap(s, f, b, f, b), 2e-3);
  EXPECT_LT(max_overlap(s, b, e, b, e), 2e-3);
  // No free grain overlaps a wall grain at the start.
  EXPECT_LT(max_overlap(s, 0, f, f, e), 0.0);
  // No free grain (smallest diameter 1 - w) can pass through either slab.
  const double probe = 0.5 * (1 - sc.polydispersity);
  EXPECT_FALSE(slab_leaks(slab_of(s, GrainType::kBottomWall), s.Lx, probe));
  EXPECT_FALSE(slab_leaks(slab_of(s, GrainType::kTopWall), s.Lx, probe));
  // The bottom wall's surface is at -(H/2 + Delta), as the row wall's (fixed bottom wall).
  EXPECT_NEAR(wall_surface(s, GrainType::kBottomWall).height, -sc.half_gap(), 1e-12);
  for (std::size_t p = f; p < e; ++p) EXPECT_TRUE(s.x[p] >= 0 && s.x[p] < s.Lx) << p;
}

TEST(AmorphousWalls, SlabsAreNotLayered) {
  // Grains next to a flat wall order in layers 1 d apart; a slab cut from such a packing would
  // be a stack of rows. Centre heights counted per half diameter across each slab: a layered
  // packing alternates full and nearly empty bins (6 against 37 grains where it was tried), an
  // amorphous one fills every bin to within its counting noise (~20 +- 4.5 here).
  const ShearCellScene sc = tiny_scene(kWide);
  const State s = prepare_packing(sc);
  for (GrainType w : {GrainType::kBottomWall, GrainType::kTopWall}) {
    const WallSlab slab = slab_of(s, w);
    double lo = 1e9, hi = -1e9;
    for (double z : slab.z) lo = std::min(lo, z), hi = std::max(hi, z);
    const int bins = static_cast<int>(std::floor((hi - lo) / 0.5));
    ASSERT_GE(bins, 4);
    std::vector<int> count(static_cast<std::size_t>(bins), 0);
    for (double z : slab.z) {
      const int k = static_cast<int>(std::floor((z - lo) / 0.5));
      if (k < bins) ++count[static_cast<std::size_t>(k)];
    }
    const double mean = 0.5 * static_cast<double>(slab.z.size()) / (hi - lo);
    for (int k = 0; k < bins; ++k) EXPECT_GT(count[static_cast<std::size_t>(k)], 0.5 * mean) << "bin " << k;
  }
}

TEST(AmorphousWalls, LeakCheckFindsAGap) {
  // A row of touching grains closes the wall; one grain taken out opens a passage of ~1 d.
  WallSlab closed;
  for (int k = 0; k < 10; ++k) {
    closed.x.push_back(0.5 + k);
    closed.z.push_back(0);
    closed.r.push_back(0.5);
  }
  EXPECT_FALSE(slab_leaks(closed, 10, 0.4));
  WallSlab open = closed;
  open.x.erase(open.x.begin() + 4);
  open.z.erase(open.z.begin() + 4);
  open.r.erase(open.r.begin() + 4);
  EXPECT_TRUE(slab_leaks(open, 10, 0.4));
  EXPECT_FALSE(slab_leaks(open, 10, 0.6));  // a 1.2 d grain does not fit through 1 d
}

TEST(AmorphousWalls, RougherThanTheRowWall) {
  const State row = prepare_packing(tiny_scene({"dem.N=600"}));
  const State am = prepare_packing(tiny_scene(kWide));
  for (GrainType w : {GrainType::kBottomWall, GrainType::kTopWall}) {
    const WallSurface r = wall_surface(row, w), a = wall_surface(am, w);
    // Every grain of a row wall is exposed, so its surface is the mean top of all its grains.
    EXPECT_EQ(r.exposed, w == GrainType::kBottomWall ? row.n_bottom : row.n_top);
    // The standard deviation of the height profile: a row of ~1 d disks ~0.1 d; the cut face of
    // a disordered packing is rougher, of order a grain radius (0.5 d).
    EXPECT_GT(a.roughness, 1.5 * r.roughness) << "row " << r.roughness << ", amorphous " << a.roughness;
    EXPECT_GT(a.roughness, 0.15);
    EXPECT_LT(a.roughness, 0.5);
    std::printf("roughness: row %.4f d, amorphous %.4f d (%zu exposed grains)\n", r.roughness, a.roughness,
                a.exposed);
  }
}

TEST(AmorphousWalls, BothWallsLoadedCentreTheSurfaces) {
  const State s =
      prepare_packing(tiny_scene({"dem.N=600", "walls.construction=amorphous", "walls.normal_control=both"}));
  const double b = wall_surface(s, GrainType::kBottomWall).height,
               t = wall_surface(s, GrainType::kTopWall).height;
  EXPECT_NEAR(b + t, 0.0, 1e-9);
  EXPECT_LT(b, t);
}

TEST(AmorphousWalls, RunResumesBitForBitAndExports) {
  const std::vector<std::string> sets{"walls.construction=amorphous", "measure.wall_series=true",
                                      "run.t_transient=0.2",          "run.t_average=1.5",
                                      "run.sample_every=0.05",        "measure.blocks=5"};
  const fs::path full = fresh_dir("am_full"), part = fresh_dir("am_part");
  ASSERT_TRUE(run_dem_job(tiny(full, sets)).completed);
  auto o2 = tiny(part, sets);
  o2.interrupt_at_step = 3001;  // inside the averaging window, between samples
  ASSERT_FALSE(run_dem_job(o2).completed);
  DemJobOptions o3;
  o3.resume = part;
  o3.progress = false;
  o3.plot = false;
  o3.threads = 2;  // results do not depend on the thread count
  ASSERT_TRUE(run_dem_job(o3).completed);
  for (const char* f : {"profiles.csv", "final.data", "walls.csv"})
    EXPECT_EQ(slurp(full / f), slurp(part / f)) << f;
  // The final state as a LAMMPS data file keeps the walls.
  const State a = read_checkpoint(full / kCheckpointFile).state, d = read_lammps_data(full / "final.data");
  EXPECT_EQ(d.n_bottom, a.n_bottom);
  EXPECT_EQ(d.n_top, a.n_top);
  EXPECT_GT(a.n_bottom, 1.5 * a.Lx);  // a slab, not a row
}

TEST(AmorphousWalls, RowGivenExplicitlyIsTheDefault) {
  const std::vector<std::string> sets{"run.t_transient=0.2", "run.t_average=0.5", "run.sample_every=0.05",
                                      "measure.blocks=5"};
  auto with = sets;
  with.push_back("walls.construction=row");
  const fs::path a = fresh_dir("row_default"), b = fresh_dir("row_given");
  const auto ra = run_dem_job(tiny(a, sets));
  ASSERT_TRUE(run_dem_job(tiny(b, with)).completed);
  for (const char* f : {"profiles.csv", "profiles_blocks.csv", "final.data"})
    EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
  // Absent keys stay absent (old run.json files still match their scenes).
  EXPECT_FALSE(ra.summary["scene"]["walls"].contains("construction"));
  EXPECT_FALSE(ra.summary["scene"]["measure"].contains("wall_series"));
  EXPECT_FALSE(fs::exists(a / "walls.csv"));
}

TEST(AmorphousWalls, BadValuesNameTheKey) {
  expect_scene_error({"walls.construction=rows"}, "walls.construction");
  expect_scene_error({"walls.construction=3"}, "walls.construction");
  expect_scene_error({"walls.construction=amorphous", "walls.amorphous_thickness=1"},
                     "walls.amorphous_thickness");
  expect_scene_error({"walls.construction=amorphous", "walls.amorphous_thickness=6"},
                     "walls.amorphous_thickness");
  expect_scene_error({"walls.amorphous_thickness=2.5"}, "walls.amorphous_thickness");  // row walls
  expect_scene_error({"walls.construction=amorphous", "walls.spacing=1.2"}, "walls.spacing");
  expect_scene_error({"walls.construction=amorphous", "walls.roughness=0.2"}, "walls.roughness");
  {
    // A LAMMPS start brings its own walls (the tiny scene without its dem.N line).
    std::string text = slurp(kTiny);
    text.replace(text.find("N = 150"), 7, "");
    ParamReader p = ParamReader::from_string(text, "tiny without N");
    p.apply_override("init.lammps_data=x.data");
    p.apply_override("walls.construction=amorphous");
    try {
      (void)read_shear_cell_scene(p, kTiny.parent_path());
      ADD_FAILURE() << "amorphous walls with init.lammps_data accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("walls.construction"), std::string::npos) << e.what();
    }
  }
  expect_scene_error({"measure.wall_series=1"}, "measure.wall_series");
  // Through the job: refused before any output exists.
  const fs::path out = fresh_dir("am_bad");
  try {
    run_dem_job(tiny(out, {"walls.construction=amorphous", "walls.amorphous_thickness=1.5"}));
    ADD_FAILURE() << "thickness 1.5 accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("walls.amorphous_thickness"), std::string::npos) << m;
    EXPECT_NE(m.find("1.5"), std::string::npos) << m;
    EXPECT_NE(m.find("[2, 5]"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST(WallSeries, MeansAreTheRunsWallStressesAndResumeKeepsThem) {
  const std::vector<std::string> sets{"measure.wall_series=true", "run.t_transient=0.2", "run.t_average=1.5",
                                      "run.sample_every=0.05", "measure.blocks=5"};
  const fs::path full = fresh_dir("ws_full"), part = fresh_dir("ws_part");
  const auto r = run_dem_job(tiny(full, sets));
  ASSERT_TRUE(r.completed);
  auto o2 = tiny(part, sets);
  o2.interrupt_at_step = 2500;
  ASSERT_FALSE(run_dem_job(o2).completed);
  DemJobOptions o3;
  o3.resume = part;
  o3.progress = false;
  o3.plot = false;
  ASSERT_TRUE(run_dem_job(o3).completed);
  EXPECT_EQ(slurp(full / "walls.csv"), slurp(part / "walls.csv"));
  // Interrupted in the transient (the checkpoint holds no accumulator yet): the same again.
  const fs::path early = fresh_dir("ws_early");
  auto o4 = tiny(early, sets);
  o4.interrupt_at_step = 300;
  ASSERT_FALSE(run_dem_job(o4).completed);
  o3.resume = early;
  ASSERT_TRUE(run_dem_job(o3).completed);
  EXPECT_EQ(slurp(full / "walls.csv"), slurp(early / "walls.csv"));

  const io::CsvTable t = io::read_csv(full / "walls.csv");
  ASSERT_EQ(t.names.size(), 7u);
  EXPECT_EQ(t.names[0], "t");
  const std::size_t n = t.columns[0].size();
  EXPECT_EQ(n, r.summary["averaging"]["samples"].get<std::size_t>());
  EXPECT_EQ(r.summary["walls"]["series"]["rows"].get<std::size_t>(), n);
  // One row per sample, run.sample_every apart, ending at the end of the run.
  const double dt = r.summary["time_step"]["dt"].get<double>();
  const double every = r.summary["averaging"]["sample_every_steps"].get<double>() * dt;
  for (std::size_t k = 1; k < n; ++k) EXPECT_NEAR(t.columns[0][k] - t.columns[0][k - 1], every, 1e-9 * every);
  EXPECT_NEAR(t.columns[0].back(), r.summary["steps"]["done"].get<double>() * dt, 1e-9);
  // The means of the series are the run's wall stresses (equal blocks: the mean of block means).
  const char* keys[4] = {"shear_stress_top", "normal_stress_top", "shear_stress_bottom",
                         "normal_stress_bottom"};
  for (std::size_t a = 0; a < 4; ++a) {
    double m = 0;
    for (double v : t.columns[a + 1]) m += v;
    m /= static_cast<double>(n);
    const double want = r.summary["walls"][keys[a]]["mean"].get<double>();
    EXPECT_NEAR(m, want, 1e-9 * (1 + std::fabs(want))) << keys[a];
  }
  // Walls below and above the grains.
  for (std::size_t k = 0; k < n; ++k) EXPECT_LT(t.columns[6][k], t.columns[5][k]);
}

}  // namespace
}  // namespace nlrheo::dem
