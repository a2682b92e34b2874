// The pipeline's side-by-side of the two non-local models (issue 17): the campaign key `model`,
// predict_group's NGF predictions and misfits, and the report's section with its verdict.
// Profiles: the gradient law's (frictional, alpha = 1) above yield with walls at I_loc, i.e.
// nearly uniform shear, where NGF's local law mu_s + b I is the same law: both models must
// predict them, and agree.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/pipeline/campaign_file.hpp"
#include "nlrheo/pipeline/model_comparison.hpp"
#include "nlrheo/pipeline/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
// (after the headers it uses: it does not include them itself)
#include "../calibration/synthetic_profiles.hpp"

namespace nlrheo::pipeline {
namespace {

const std::string kTiny = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/dem_tiny.toml";

std::string group_with(const std::string& keys) {
  return "[[group]]\nname = \"g\"\nscene = \"" + kTiny + "\"\n" + keys + "runs = [ { name = \"a\" } ]\n";
}

TEST(NgfComparison, CampaignKeyModelIsValidated) {
  EXPECT_EQ(read_campaign_text(group_with("model = \"both\"\n"), "c.toml", ".").groups[0].model, "both");
  EXPECT_EQ(read_campaign_text(group_with(""), "c.toml", ".").groups[0].model, "gradient");
  for (const char* bad : {"model = \"ngf\"\n", "model = \"both\"\ncalibrate = false\n",
                          "model = \"both\"\ncalibrate = \"mu_only\"\n"}) {
    try {
      (void)read_campaign_text(group_with(bad), "c.toml", ".");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("model"), std::string::npos) << e.what();
    }
  }
}

TEST(NgfComparison, BothModelsPredictEveryProfileAndTheReportJudges) {
  const auto& law = test::kFrictionalLaw;
  std::vector<calibration::ProfileData> profiles;
  for (double Y : {1.1, 1.3, 1.5}) profiles.push_back(test::synthetic_profile(law, Y));
  nlohmann::json cal = {{"mu_c", {{"value", law.mu_c}}},
                        {"b", {{"value", law.b}}},
                        {"alpha", {{"value", law.alpha}}},
                        {"nu", {{"value", law.nu}}}};
  const double A = std::sqrt(law.nu * law.mu_c);  // the mapping: the same length below yield
  cal["ngf"] = {{"A", {{"value", A}, {"error", 0.01}, {"n_profiles", 3}}},
                {"mu_s", {{"value", law.mu_c}, {"error", 0.0}}},
                {"b", {{"value", law.b}, {"error", 0.0}}}};
  Campaign c = read_campaign_text(group_with("model = \"both\"\n"), "c.toml", ".");
  const CampaignGroup& g = c.groups[0];
  const auto out = std::filesystem::temp_directory_path() / ("nlrheo-ngf-cmp-" + std::to_string(::getpid()));
  std::vector<std::string> warnings;
  const auto summary = calibration::CalibrationSummary::from_json(cal);
  const nlohmann::json rows = predict_group(g, profiles, summary, out, false, warnings);
  ASSERT_EQ(rows.size(), profiles.size());
  for (const auto& row : rows) {
    ASSERT_TRUE(row.contains("ngf")) << row.dump();
    ASSERT_EQ(row["ngf"]["status"], "flowing") << row.dump();
    const double du = std::fabs(row["delta_u_dem"].get<double>());
    // The generating law predicts its own profile; NGF, the same local law, nearly so.
    EXPECT_LT(row["gradient"]["rms_u"].get<double>(), 1e-4 * du) << row.dump();  // walls at 1.0001 I_loc
    EXPECT_LT(row["ngf"]["rms_u"].get<double>(), 1e-3 * du) << row.dump();
    EXPECT_GT(row["ngf"]["points_edge"].get<int>(), 0);
    EXPECT_EQ(row["gradient"]["rms_u"], row["rms_u"]);  // the gradient row's own numbers, repeated
  }
  // NGF's columns come after the gradient law's: its model and its residual u_model_ngf - u_dem.
  const auto names = io::read_csv(out / "g" / "predictions" / (profiles[0].source + ".csv")).names;
  ASSERT_GE(names.size(), 2u);
  EXPECT_EQ(names[names.size() - 2], "u_model_ngf");
  EXPECT_EQ(names.back(), "residual_ngf");

  ReportInput in;
  in.campaign = &c;
  GroupReport gr;
  gr.group = &g;
  gr.calibrated = true;
  gr.calibration = cal;
  gr.summary = summary;
  gr.predictions = rows;
  in.groups.push_back(gr);
  std::ostringstream md;
  model_comparison_section(md, in);
  const std::string text = md.str();
  EXPECT_NE(text.find("## The two non-local models side by side"), std::string::npos);
  EXPECT_NE(text.find("**Verdict, g:** all runs (3 runs): gradient better"), std::string::npos) << text;
  EXPECT_NE(text.find("above yield (3 runs)"), std::string::npos) << text;
  EXPECT_NE(text.find("below yield: no run"), std::string::npos) << text;
  // A group without NGF predictions adds nothing.
  in.groups[0].predictions = nlohmann::json::array();
  std::ostringstream none;
  model_comparison_section(none, in);
  EXPECT_TRUE(none.str().empty());
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace nlrheo::pipeline
