// `nlrheo calibrate --joint` as a user meets it (issue 30 item 4; docs/joint_fit.md): the
// committed frictional data sets (two buffered-cell runs, the uniform-shear mu(I) points, the
// incline's brackets) give joint_fit.json with both models and the leave-one-out rows, and
// joint_fit.md; bad input is exit 2 with one line and nothing written.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp

const std::string kData = std::string(NLRHEO_SOURCE_DIR) + "/data/calibration/";
const std::string kRuns = kData + "frictional/runs/Yb0.8 " + kData + "frictional/runs/Yb1.2";
const std::string kSets = " --joint-uniform-shear " + kData +
                          "uniform_shear/frictional/calibration/calibration.json" + " --joint-incline " +
                          kData + "incline/threshold_fit.json";
const std::string kStart = " --joint-start " + kData + "frictional/calibration/calibration.json";

TEST(CalibrateJointCli, CommittedSetsGiveBothModelsAndTheLeaveOneOutTable) {
  const fs::path out = scratch("joint");
  const RunResult r = run("calibrate --joint " + kRuns + kSets + kStart + " --model both -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "joint_fit.json"));
  for (const char* m : {"gradient", "ngf"}) {
    SCOPED_TRACE(m);
    const auto& joint = j[m]["joint"];
    EXPECT_EQ(joint["fitted_on"].size(), 3u);
    EXPECT_EQ(joint["sets"]["uniform_shear"]["points"], 6);
    EXPECT_EQ(joint["sets"]["incline"]["points"], 4);
    EXPECT_EQ(joint["sets"]["bulk_creep"]["runs"], 2);
    for (const auto& [name, p] : joint["parameters"].items()) {
      EXPECT_TRUE(p["value"].is_number()) << name;
      EXPECT_TRUE(p["held"].is_boolean()) << name;
    }
    ASSERT_EQ(j[m]["leave_one_out"].size(), 3u);
    for (const auto& row : j[m]["leave_one_out"]) {
      EXPECT_EQ(row["fitted_on"].size(), 2u);
      EXPECT_TRUE(row["misfit"]["chi2"].is_number()) << row["held_out"];
      EXPECT_FALSE(row["misfit"]["fitted"].get<bool>());
      EXPECT_TRUE(row["consistency"]["dof"].is_number_integer());
    }
  }
  EXPECT_EQ(j["inputs"]["bulk_creep"].size(), 2u);
  const std::string md = slurp(out / "joint_fit.md");
  EXPECT_NE(md.find("| data set held out |"), std::string::npos) << md;
  EXPECT_NE(r.out.find("without incline"), std::string::npos) << r.out;
}

TEST(CalibrateJointCli, BadInputIsRefusedWithNothingWritten) {
  expect_refused(
      "calibrate",
      {{"--joint " + kRuns + kSets, "--joint-start"},
       {"--joint " + kRuns + kStart + " --joint-incline /nonexistent/threshold_fit.json",
        "--joint-incline /nonexistent/threshold_fit.json: cannot be read"},
       {"--joint " + kRuns + kStart + " --joint-uniform-shear " + kData + "incline/threshold_fit.json",
        "--joint-uniform-shear"},
       {"--joint " + kRuns + kSets + " --joint-start " + kData + "incline/threshold_fit.json", "no key mu_c"},
       {"--joint-start x.json " + kRuns, "--joint"},
       {"--joint --incline " + kRuns + kSets + kStart, "--incline"}});
}

}  // namespace
