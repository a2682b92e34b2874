// `nlrheo dem` on incline scenes as a user meets it: a bad incline key is exit 2 with one line
// naming it and nothing written; the shipped example scene is valid (a few steps of it run).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using nlrheo::test_cli::run;
using nlrheo::test_cli::RunResult;
using nlrheo::test_cli::scratch;
using nlrheo::test_cli::slurp;

const std::string kIncline = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/dem_incline.toml";

void expect_dem_input_error(const std::string& sets, const std::string& needle) {
  const fs::path out = scratch("incline-bad");
  const RunResult r = run("dem " + kIncline + " " + sets + " --no-plot -o " + out.string());
  EXPECT_EQ(r.code, 2) << sets << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out)) << "output written for a bad scene: " << sets;
}

TEST(DemInclineCli, BadInclineKeysExitTwoNamingTheKey) {
  expect_dem_input_error("--set incline.theta=90", "incline.theta = 90");
  expect_dem_input_error("--set incline.theta=-5", "incline.theta = -5");
  expect_dem_input_error("--set incline.L_x=1", "incline.L_x = 1");
  expect_dem_input_error("--set incline.h=0.5", "incline.h = 0.5");
  expect_dem_input_error("--set incline.stop_ke=-1", "incline.stop_ke = -1");
  expect_dem_input_error("--set incline.theta_start=30", "incline.t_start");
  expect_dem_input_error("--set scene.geometry=slab", "scene.geometry");
  expect_dem_input_error("--set cell.H=20", "cell.H");
  expect_dem_input_error("--set walls.P_w=2", "walls.P_w");
  expect_dem_input_error("--set incline.hh=3", "incline.hh");
}

TEST(DemInclineCli, ExampleSceneRunsAndReportsTheIncline) {
  const fs::path out = scratch("incline-good");
  fs::remove_all(out);
  const RunResult r = run("dem " + kIncline +
                          " --set run.t_transient=1 --set run.t_average=2 --set incline.stop_time=1 "
                          "--set incline.L_x=6 --set incline.h=4 --set measure.blocks=2 --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "run.json"));
  EXPECT_EQ(j["geometry"], "incline");
  EXPECT_EQ(j["grains"]["top_wall"], 0);
  EXPECT_EQ(j["walls"]["mode"], "fixed");
  EXPECT_TRUE(j["incline"].contains("flowing"));
  EXPECT_TRUE(fs::exists(out / "final.data"));
  EXPECT_NE(slurp(out / "profiles.csv").find(",I,I_err\n"), std::string::npos);
}

}  // namespace
