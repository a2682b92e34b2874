// The main job end to end (label `slow`: a few minutes on 2 cores): the embedded default
// campaign of `nlrheo pipeline` runs its five DEM runs, calibrates, predicts every profile and
// writes the report. Asserts what the campaign is for: a calibration whose frictional mu_c agrees
// with the paper's 0.267 within three of its own standard errors, which must be below 15 % (the
// five short runs give +-0.03; a round-off change in the DEM moves the estimate by about one
// error, since the trajectories are chaotic), and a continuum prediction for every run.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "nlrheo/pipeline/pipeline.hpp"

namespace fs = std::filesystem;
using namespace nlrheo::pipeline;

TEST(PipelineDefault, CalibratesAndPredictsEveryRun) {
  const fs::path out = fs::temp_directory_path() / "nlrheo_slow_pipeline_default";
  fs::remove_all(out);
  PipelineOptions o;
  o.campaign = default_campaign();
  o.out = out;
  o.plot = false;
  o.jobs = 2;
  const PipelineResult r = run_pipeline(o);
  ASSERT_TRUE(r.completed);
  EXPECT_EQ(r.runs_done, r.runs_total);
  const auto& g = r.summary.at("groups").at(0);
  ASSERT_TRUE(g.contains("calibration")) << g.dump(1);
  const double mu_c = g.at("calibration").at("mu_c").at("value").get<double>();
  const double nu = g.at("calibration").at("nu").at("value").get<double>();
  const double mu_c_err = g.at("calibration").at("mu_c").at("error").get<double>();
  std::printf("default campaign: mu_c = %.4f +- %.4f, nu = %.3g\n", mu_c, mu_c_err, nu);
  EXPECT_LT(mu_c_err, 0.15 * 0.267);
  EXPECT_NEAR(mu_c, 0.267, 3 * mu_c_err);
  EXPECT_GT(nu, 0.5);
  EXPECT_LT(nu, 30.0);
  ASSERT_EQ(g.at("predictions").size(), o.campaign.groups[0].runs.size());
  for (const auto& p : g.at("predictions")) EXPECT_EQ(p.at("status"), "flowing") << p.dump();
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_TRUE(fs::exists(out / "frictional/calibration/rheology.toml"));
  // Every estimator of nu is in the summary and the report, and one without a value says why.
  const auto& est = g.at("calibration").at("nu_estimates");
  std::ifstream in(out / "report.md");
  const std::string report{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  for (const char* k : {"sinh_lengths", "bulk_creep", "whole_profile"}) {
    ASSERT_TRUE(est.contains(k)) << k;
    const std::size_t row = report.find(std::string("[") + k + ",");
    ASSERT_NE(row, std::string::npos) << k << " missing from the report";
    const std::string line = report.substr(row, report.find('\n', row) - row);
    if (!est.at(k).at("value").is_number()) EXPECT_NE(line.find("no value:"), std::string::npos) << line;
    std::printf("default campaign: nu[%s] = %s\n", k, est.at(k).at("value").dump().c_str());
  }
}
