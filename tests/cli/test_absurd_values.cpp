// The cases of issue 16 that once hung, crashed or ended in a solver failure, each now refused
// by the scene reader (exit 2, one line naming the key, nothing written); and the DEM's
// measure.mu_c default, which exists for the paper's two grain frictions only.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using nlrheo::test_cli::run;
using nlrheo::test_cli::RunResult;
using nlrheo::test_cli::scratch;

const std::string kScenes = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/";

void expect_refused(const std::string& command, const std::string& args, const std::string& needle) {
  const fs::path out = scratch("out-absurd");
  const RunResult r = run(command + " " + args + " -o " + out.string() + " --no-plot -q");
  EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out)) << "output written for a refused scene: " << args;
}

TEST(AbsurdValues, ContinuumScenesAreRefusedBeforeTheSolver) {
  // Once: CVODE gave up (exit 3), or field2d.L_z = 1e308 never ended.
  const std::string cell = kScenes + "shear_cell_frictional.toml";
  expect_refused("solve", cell + " --set rheology.alpha=2.5e3",
                 "rheology.alpha = 2500.0: must be in [0.01, 10]");
  expect_refused("solve", cell + " --set rheology.alpha=1e308", "rheology.alpha = ");
  expect_refused("solve", cell + " --set rheology.nu=1e-320", "rheology.nu = ");
  expect_refused("solve", cell + " --set rheology.b=1e-320", "subnormal");
  expect_refused("solve", kScenes + "incline.toml --set incline.h=1e308", "incline.h = ");
  expect_refused("solve", kScenes + "annulus.toml --set annulus.R_o=9e18", "annulus.R_o = ");
  expect_refused("solve", kScenes + "field2d_shear_band.toml --set field2d.L_z=1e308", "field2d.L_z = ");
}

TEST(AbsurdValues, DemScenesAreRefusedBeforeAnyGrainIsPlaced) {
  // Once: "internal error: vector::_M_default_append", an allocation failure, or no end.
  const std::string tiny = kScenes + "dem_tiny.toml";
  expect_refused("dem", tiny + " --set cell.Delta=1e308", "cell.Delta = ");
  expect_refused("dem", tiny + " --set walls.P_w=1e-320", "subnormal");
  expect_refused("dem", tiny + " --set buffer.g=1e15", "buffer.g = ");
  expect_refused("dem", tiny + " --set measure.bin=1e-9", "measure.bin = ");
  expect_refused("dem", tiny + " --set dem.n_c=1e308", "dem.n_c = ");
}

TEST(AbsurdValues, DemCriticalFrictionDefaultsToThePapersForItsTwoFrictions) {
  // mu_p = 0.3 is no grain of the paper: its mu_c must be given.
  expect_refused("dem", kScenes + "dem_tiny.toml --set dem.mu_p=0.3",
                 "measure.mu_c = (missing): required with dem.mu_p = 0.3");
}

}  // namespace
