// The cases of issue 16 that once hung, crashed or ended in a solver failure, each now refused
// by the scene reader (exit 2, one line naming the key, nothing written); and the DEM's
// measure.mu_c default, which exists for the paper's two grain frictions only.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cli_helpers.hpp"

namespace {

using nlrheo::test_cli::BadInput;
using nlrheo::test_cli::expect_refused;

const std::string kScenes = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/";
const std::string kQuiet = " --no-plot -q";  // after "-o OUT": no plot, no progress lines

TEST(AbsurdValues, ContinuumScenesAreRefusedBeforeTheSolver) {
  // Once: CVODE gave up (exit 3), or field2d.L_z = 1e308 never ended.
  const std::string cell = kScenes + "shear_cell_frictional.toml";
  const std::vector<BadInput> cases = {
      {cell + " --set rheology.alpha=2.5e3", "rheology.alpha = 2500.0: must be in [0.01, 10]"},
      {cell + " --set rheology.alpha=1e308", "rheology.alpha = "},
      {cell + " --set rheology.nu=1e-320", "rheology.nu = "},
      {cell + " --set rheology.b=1e-320", "subnormal"},
      {kScenes + "incline.toml --set incline.h=1e308", "incline.h = "},
      {kScenes + "annulus.toml --set annulus.R_o=9e18", "annulus.R_o = "},
      {kScenes + "field2d_shear_band.toml --set field2d.L_z=1e308", "field2d.L_z = "},
  };
  expect_refused("solve", cases, kQuiet);
}

TEST(AbsurdValues, DemScenesAreRefusedBeforeAnyGrainIsPlaced) {
  // Once: "internal error: vector::_M_default_append", an allocation failure, or no end.
  const std::string tiny = kScenes + "dem_tiny.toml";
  const std::vector<BadInput> cases = {
      {tiny + " --set cell.Delta=1e308", "cell.Delta = "},
      {tiny + " --set walls.P_w=1e-320", "subnormal"},
      {tiny + " --set buffer.g=1e15", "buffer.g = "},
      {tiny + " --set measure.bin=1e-9", "measure.bin = "},
      {tiny + " --set dem.n_c=1e308", "dem.n_c = "},
  };
  expect_refused("dem", cases, kQuiet);
}

TEST(AbsurdValues, DemCriticalFrictionDefaultsToThePapersForItsTwoFrictions) {
  // mu_p = 0.3 is no grain of the paper: its mu_c must be given.
  expect_refused("dem",
                 {{kScenes + "dem_tiny.toml --set dem.mu_p=0.3",
                   "measure.mu_c = (missing): required with dem.mu_p = 0.3"}},
                 kQuiet);
}

}  // namespace
