// A campaign group with joint_uniform_shear / joint_incline (issue 30 item 4; docs/joint_fit.md):
// after its calibration the pipeline fits one law to its bulk creep and those sets, writes
// joint_fit.json beside calibration.json and shows the tables in the report. The group's runs
// are committed DEM runs of the paper campaign, laid out as the pipeline lays out its runs, so
// they are reused (no DEM). Keys on groups they do not apply to are refused.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nlrheo/core/error.hpp"
#include "nlrheo/pipeline/pipeline.hpp"

namespace fs = std::filesystem;
using namespace nlrheo;
using namespace nlrheo::pipeline;

namespace {
const std::string kData = std::string(NLRHEO_SOURCE_DIR) + "/data/";

std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// The paper campaign's settings and five of its frictional runs (one below yield).
std::string campaign(const std::string& group_keys) {
  return "[campaign]\nset = [\"run.t_transient=100\", \"run.t_average=400\", \"run.sample_every=0.2\", "
         "\"run.checkpoint_every=50\", \"measure.blocks=8\", \"walls.normal_control=both\"]\n"
         "[[group]]\nname = \"frictional\"\nscene = \"" +
         kData + "scenes/dem_shear_cell_frictional.toml\"\nalpha = 1.0\nnonlinear_fit = \"nu\"\n" +
         group_keys +
         "runs = [\n"
         "  { name = \"Yb0.8\", set = [\"buffer.g=0.42\", \"walls.U_w=0.66\"] },\n"
         "  { name = \"Yb1.1\", set = [\"buffer.g=0.083\", \"walls.U_w=1.0\"] },\n"
         "  { name = \"Yb1.2\", set = [\"buffer.g=0.083\", \"walls.U_w=1.66\"] },\n"
         "  { name = \"Yb1.4\", set = [\"buffer.g=0.083\", \"walls.U_w=3.0\"] },\n"
         "  { name = \"Yb1.6\", set = [\"buffer.g=0.083\", \"walls.U_w=4.4\"] },\n]\n";
}

const std::string kJointFiles = "joint_uniform_shear = \"" + kData +
                                "calibration/uniform_shear/frictional/calibration/calibration.json\"\n"
                                "joint_incline = \"" +
                                kData + "calibration/incline/threshold_fit.json\"\n";
const std::string kJointKeys = kJointFiles + "model = \"both\"\n";

TEST(JointPipeline, AGroupWithJointKeysGetsTheJointFitAndItsReportSection) {
  const fs::path out = fs::temp_directory_path() / "nlrheo_test_joint_pipeline";
  fs::remove_all(out);
  fs::create_directories(out / "frictional");
  for (const char* r : {"Yb0.8", "Yb1.1", "Yb1.2", "Yb1.4", "Yb1.6"})
    fs::copy(kData + "calibration/frictional/runs/" + r, out / "frictional" / r, fs::copy_options::recursive);
  PipelineOptions o;
  o.campaign = read_campaign_text(campaign(kJointKeys), "c.toml", ".");
  o.out = out;
  o.plot = false;
  const PipelineResult r = run_pipeline(o);
  ASSERT_TRUE(r.completed);
  EXPECT_EQ(r.runs_reused, 5);  // the committed runs: no DEM
  const auto j = nlohmann::json::parse(read(out / "frictional/calibration/joint_fit.json"));
  for (const char* m : {"gradient", "ngf"}) {
    SCOPED_TRACE(m);
    EXPECT_EQ(j[m]["joint"]["fitted_on"].size(), 3u);
    EXPECT_EQ(j[m]["joint"]["sets"]["bulk_creep"]["runs"], 5);
    EXPECT_EQ(j[m]["leave_one_out"].size(), 3u);
  }
  // The start is the group's own calibration (alpha held at 1 there).
  const auto cal = nlohmann::json::parse(read(out / "frictional/calibration/calibration.json"));
  EXPECT_DOUBLE_EQ(j["gradient"]["start"][0].get<double>(), cal["mu_c"]["value"].get<double>());
  const std::string report = read(out / "report.md");
  EXPECT_NE(report.find("## Joint calibration"), std::string::npos);
  EXPECT_NE(report.find("| data set held out |"), std::string::npos);
  EXPECT_EQ(r.summary["groups"][0]["joint_fit_file"], "frictional/calibration/joint_fit.json");
}

TEST(JointPipeline, JointKeysAreRefusedWhereTheyDoNotApply) {
  auto error_of = [](const std::string& text) {
    try {
      (void)read_campaign_text(text, "c.toml", ".");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string study = error_of(campaign("calibrate = false\n" + kJointFiles));
  EXPECT_NE(study.find("group.frictional.joint"), std::string::npos) << study;
  EXPECT_NE(error_of(campaign("joint_incline = \"/nonexistent.json\"\n")).find("no such file"),
            std::string::npos);
  EXPECT_EQ(error_of(campaign(kJointKeys)), "");
}

}  // namespace
