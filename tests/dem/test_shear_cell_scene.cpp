// The shear cell's scene: bad scenes refused up front naming their key (and nothing written),
// and the keys that shape the packing and the walls (spacing, polydispersity, roughness).
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/dem/shear_cell.hpp"

#include "helpers.hpp"
#include "job_helpers.hpp"

namespace nlrheo::dem {
namespace {

namespace fs = std::filesystem;
using namespace testing;  // the tiny cell and its helpers (helpers.hpp, job_helpers.hpp)

struct BadCase {
  std::vector<std::string> sets;
  std::string key;
};

TEST(ShearCell, BadScenesNameTheKeyAndWriteNothing) {
  const std::vector<BadCase> cases = {
      {{"dem.e=1.5"}, "dem.e"},
      {{"dem.mu_p=-0.1"}, "dem.mu_p"},
      {{"dem.damp_t=-0.5"}, "dem.damp_t"},
      {{"dem.mu_p=0", "dem.damp_t=0.5"}, "dem.damp_t"},  // a dashpot without tangential force
      {{"dem.n_c=5"}, "dem.n_c"},
      {{"dem.kn_over_P=0"}, "dem.kn_over_P"},
      {{"walls.tau=0.3"}, "walls.tau"},  // both U_w and tau
      {{"walls.P_w=-1"}, "walls.P_w"},
      {{"measure.bin=0.8"}, "measure.bin"},
      {{"dem.N=10"}, "dem.N"},         // box shorter than the minimum period
      {{"cell.L_x=12"}, "cell.L_x"},   // both N and L_x
      {{"buffer.gg=1"}, "buffer.gg"},  // misspelt key
      {{"run.t_average=0"}, "run.t_average"},
  };
  for (const auto& c : cases) {
    const fs::path out = fresh_dir("bad");
    try {
      run_dem_job(tiny(out, c.sets));
      ADD_FAILURE() << "no error for " << c.sets[0];
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.key), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out)) << "output written for " << c.sets[0];
  }
}

TEST(ShearCell, TimeStepTooLargeIsRefusedUpFront) {
  const fs::path out = fresh_dir("dt");
  // An explicit dt instead of n_c; t_c/10 is about 1.6e-3 at k_n/P = 1e4.
  DemJobOptions o = tiny(out);
  o.scene = tiny_variant("dt", "n_c = 50", "dt = 0.01");
  try {
    run_dem_job(o);
    ADD_FAILURE() << "dt = 0.01 accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("dem.dt"), std::string::npos) << m;
    EXPECT_NE(m.find("t_c/10"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST(ShearCell, WallSpacingSetsTheWallGrainsAndIsChecked) {
  ParamReader p = ParamReader::from_file(kTiny);
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  const State flat = prepare_packing(sc);
  EXPECT_EQ(flat.n_bottom, static_cast<std::size_t>(std::llround(flat.Lx)));  // ~1 d apart (default)
  EXPECT_FALSE(p.resolved()["walls"].contains("spacing"));  // absent stays absent (old run.json match)

  ParamReader q = ParamReader::from_file(kTiny);
  q.apply_override("walls.spacing=1.5");
  const auto rough = read_shear_cell_scene(q, kTiny.parent_path());
  const State r = prepare_packing(rough);
  EXPECT_EQ(r.n_bottom, static_cast<std::size_t>(std::llround(r.Lx / 1.5)));
  EXPECT_EQ(r.n_top, r.n_bottom);
  EXPECT_EQ(r.n_free, flat.n_free);

  expect_scene_error({"walls.spacing=1.7"}, "walls.spacing");
}

TEST(ShearCell, PolydispersitySetsTheDiametersAndIsChecked) {
  ParamReader p = ParamReader::from_file(kTiny);
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  EXPECT_FALSE(p.resolved()["dem"].contains("polydispersity"));  // absent stays absent
  const State base = prepare_packing(sc);
  for (double w : {0.1, 0.3}) {
    ParamReader q = ParamReader::from_file(kTiny);
    q.apply_override(fmt::format("dem.polydispersity={}", w));
    const State s = prepare_packing(read_shear_cell_scene(q, kTiny.parent_path()));
    EXPECT_EQ(s.n_free, base.n_free);
    // Diameters uniform in [1 - w, 1 + w]: all inside, mean 1 and variance w^2/3 to within the
    // sampling error of n grains (4 standard errors).
    double sum = 0, sum2 = 0, lo = 2, hi = 0;
    for (std::size_t k = 0; k < s.size(); ++k) {
      const double d = 2 * s.r[k];
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      if (k < s.n_free) {
        sum += d;
        sum2 += d * d;
      }
    }
    const double n = static_cast<double>(s.n_free), mean = sum / n, var = sum2 / n - mean * mean;
    EXPECT_GE(lo, 1 - w);
    EXPECT_LE(hi, 1 + w);
    EXPECT_GT(hi - lo, 1.8 * w);  // the whole range is used
    EXPECT_NEAR(mean, 1.0, 4 * w / std::sqrt(3 * n));
    EXPECT_NEAR(var / (w * w / 3), 1.0, 4 * std::sqrt(0.8 / n));  // var of d^2 terms: 4/5 (w^2/3)^2
  }
  // The default (0.2) is the paper's +-20 %, as before the key existed.
  ParamReader q = ParamReader::from_file(kTiny);
  q.apply_override("dem.polydispersity=0.2");
  const State same = prepare_packing(read_shear_cell_scene(q, kTiny.parent_path()));
  ASSERT_EQ(same.size(), base.size());
  for (std::size_t k = 0; k < same.size(); ++k) ASSERT_EQ(same.r[k], base.r[k]);
  // Wider sizes: narrower wall spacing allowed (the gaps must stay below the smallest grain).
  for (const char* bad : {"dem.polydispersity=0.5", "dem.polydispersity=-0.1"})
    expect_scene_error({bad}, "dem.polydispersity");
  expect_scene_error({"dem.polydispersity=0.35", "walls.spacing=1.5"}, "walls.spacing");
}

TEST(ShearCell, WallRoughnessSetsWallGrainsBackAndIsChecked) {
  ParamReader p = ParamReader::from_file(kTiny);
  const State flat = prepare_packing(read_shear_cell_scene(p, kTiny.parent_path()));
  EXPECT_FALSE(p.resolved()["walls"].contains("roughness"));  // absent stays absent

  ParamReader q = ParamReader::from_file(kTiny);
  q.apply_override("walls.spacing=1.2");
  q.apply_override("walls.roughness=0.9");
  const State r = prepare_packing(read_shear_cell_scene(q, kTiny.parent_path()));
  ASSERT_EQ(r.n_free, flat.n_free);
  // The free grains are the same packing; only the wall grains move back.
  for (std::size_t k = 0; k < r.n_free; ++k) ASSERT_EQ(r.z[k], flat.z[k]);
  const double zb = flat.z[flat.n_free], zt = flat.z[flat.n_free + flat.n_bottom];
  double lo_b = 0, lo_t = 0, max_reach = 0;
  for (std::size_t k = 0; k < r.n_bottom; ++k) {
    const std::size_t b = r.n_free + k, t = r.n_free + r.n_bottom + k;
    const double db = zb - r.z[b], dt = r.z[t] - zt;  // depth behind the flat row's centres
    EXPECT_GE(db, 0.0);
    EXPECT_LE(db, 0.9);
    EXPECT_GE(dt, 0.0);
    EXPECT_LE(dt, 0.9);
    lo_b = std::max(lo_b, db);
    lo_t = std::max(lo_t, dt);
    // Neighbouring wall grains (periodic in x) stay close enough that no free grain passes.
    const std::size_t b2 = r.n_free + (k + 1) % r.n_bottom;
    double dx = r.x[b2] - r.x[b];
    dx -= r.Lx * std::round(dx / r.Lx);
    const double gap = std::hypot(dx, r.z[b2] - r.z[b]) - r.r[b] - r.r[b2];
    max_reach = std::max(max_reach, gap);
  }
  EXPECT_GT(lo_b, 0.3);  // really rough, not a flat row
  EXPECT_GT(lo_t, 0.3);
  EXPECT_LT(max_reach, 0.8);

  for (const char* bad : {"walls.roughness=1.2", "walls.roughness=-0.1"})
    expect_scene_error({bad}, "walls.roughness");
}

}  // namespace
}  // namespace nlrheo::dem
