// `nlrheo calibrate` as a user meets it: the example data set out of the box, exit codes, one-line
// messages, nothing written for bad input, and a rheology.toml that `nlrheo solve` accepts.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp

const std::string kSynthetic = std::string(NLRHEO_SOURCE_DIR) + "/data/calibration/synthetic/*";

TEST(CalibrateCli, ExampleDataSetCalibratesAndTheSnippetSolves) {
  const fs::path out = scratch("cal");
  const RunResult r = run("calibrate " + kSynthetic + " -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  for (const char* k : {"mu_c", "b", "alpha", "nu"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k]["value"].is_number()) << k;
    EXPECT_TRUE(j[k]["error"].is_number()) << k;
  }
  EXPECT_NEAR(j["mu_c"]["value"].get<double>(), 0.267, 1e-5);
  EXPECT_NEAR(j["nu"]["value"].get<double>(), 8.08, 0.05);
  EXPECT_EQ(j["covariance"]["matrix"].size(), 4u);
  EXPECT_EQ(j["profiles"].size(), 9u);
  EXPECT_TRUE(j.contains("nu_linear"));
  if (r.err.find("warning") == std::string::npos) {  // a plot that cannot be made is only a warning
    for (const char* png : {"mu_I.png", "ell_Y.png", "profiles.png"})
      EXPECT_TRUE(fs::exists(out / png)) << png << r.err;
  }

  // The snippet in a scene: nlrheo solve accepts it (unknown keys would be exit 2).
  const std::string snippet = slurp(out / "rheology.toml");
  ASSERT_NE(snippet.find("[rheology]"), std::string::npos);
  const fs::path scene = scratch("scene.toml");
  std::ofstream(scene) << snippet
                       << "[scene]\ngeometry = \"shear_cell\"\n[cell]\nH = 45.0\nDelta = 5.0\nY_b = 0.9\nP_b "
                          "= 1.0\nP_w = 0.6\n"
                          "[grid]\nn = 401\n";
  const fs::path solved = scratch("solved");
  const RunResult s = run("solve " + scene.string() + " --no-plot -o " + solved.string());
  EXPECT_EQ(s.code, 0) << s.err;
  EXPECT_TRUE(fs::exists(solved / "summary.json"));
}

// --model both on the example set (profiles of the gradient law, alpha = 1, nu = 8.08): NGF's mu_s
// and b are the gradient fit's, and A_k = l_k sqrt(|mu_k - mu_s|) is sqrt(nu mu_c) below yield
// (l_< = sqrt(nu/(1 - Y)) is xi under the mapping) but sqrt(Y nu mu_c) above (l_> carries sqrt(Y)):
// the lengths above yield tell the two models apart. rheology_ngf.toml solves as a scene.
TEST(CalibrateCli, ModelBothWritesTheNgfTableBesideTheGradientOne) {
  const fs::path out = scratch("cal-both");
  const RunResult r = run("calibrate " + kSynthetic + " --model both --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  ASSERT_TRUE(j.contains("ngf"));
  EXPECT_EQ(j["options"]["model"], "both");
  EXPECT_NEAR(j["ngf"]["mu_s"]["value"].get<double>(), 0.267, 1e-6);
  EXPECT_NEAR(j["ngf"]["b"]["value"].get<double>(), 1.148, 1e-6);
  const double nu = 8.08, mu_c = 0.267;
  ASSERT_EQ(j["ngf"]["per_run"].size(), 9u);
  for (const auto& run_k : j["ngf"]["per_run"]) {
    const double Y = run_k["mu"].get<double>() / mu_c;
    const double expected = std::sqrt((Y > 1 ? Y : 1.0) * nu * mu_c);
    EXPECT_NEAR(run_k["A"].get<double>() / expected, 1.0, 1e-3) << "Y = " << Y;
  }
  // The printout has one line per estimator of A in ngf.A_estimates, its value to 4 digits and
  // its profile count; "-" where the estimator has no value.
  ASSERT_EQ(j["ngf"]["A_estimates"].size(), 3u);
  for (const auto& [name, e] : j["ngf"]["A_estimates"].items()) {
    std::ostringstream head;
    head << "  A[" << std::left << std::setw(13) << name << "] = ";
    const auto at = r.out.find(head.str());
    ASSERT_NE(at, std::string::npos) << name << " is not printed:\n" << r.out;
    const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
    const std::string printed =
        line.substr(head.str().size(), line.find(' ', head.str().size()) - head.str().size());
    if (e["value"].is_number()) EXPECT_NEAR(std::stod(printed) / e["value"].get<double>(), 1.0, 5e-4) << line;
    else EXPECT_EQ(printed, "-") << line;
    EXPECT_NE(line.find("; " + e["n_profiles"].dump() + " profiles)"), std::string::npos) << line;
  }
  const std::string gradient = slurp(out / "rheology.toml"), ngf = slurp(out / "rheology_ngf.toml");
  EXPECT_EQ(gradient.find("model"), std::string::npos);
  EXPECT_NE(ngf.find("model = \"ngf\""), std::string::npos);
  const fs::path scene = scratch("ngf-scene.toml");
  std::ofstream(scene) << ngf << "[cell]\nH = 45.0\nDelta = 5.0\nY_b = 0.9\nP_w = 0.6\n[grid]\nn = 401\n";
  const RunResult s = run("solve " + scene.string() + " --no-plot -o " + scratch("ngf-solved").string());
  EXPECT_EQ(s.code, 0) << s.err;
}

TEST(CalibrateCli, FixedAlphaIsReported) {
  const fs::path out = scratch("cal-alpha");
  const RunResult r = run("calibrate " + kSynthetic + " --alpha 1 --no-plot -q -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  EXPECT_EQ(j["alpha"]["value"].get<double>(), 1.0);
  EXPECT_TRUE(j["alpha"]["fixed"].get<bool>());
}

TEST(CalibrateCli, GivenRheologyCalibratesNuFromOneProfile) {
  // Issue 14: mu(I) given, nu from every estimator; one profile is enough (it was refused: "need
  // at least 4").
  const fs::path dir = scratch("given");
  fs::create_directories(dir);
  std::ofstream(dir / "rheology.toml")
      << "# the paper's frictional law\n[rheology]\nlaw = \"power\"\nmu_c = 0.267\n"
         "b = 1.148\nalpha = 1\nnu = 5\n";
  const std::string profile =
      std::string(NLRHEO_SOURCE_DIR) + "/data/calibration/synthetic/frictional_Y0.800.csv";
  const fs::path out = scratch("cal-given");
  const RunResult r = run("calibrate " + profile + " --rheology " + (dir / "rheology.toml").string() +
                          " --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  EXPECT_EQ(j["mu_c"]["value"].get<double>(), 0.267);
  EXPECT_EQ(j["profiles"].size(), 1u);
  for (const char* k : {"sinh_lengths", "bulk_creep", "whole_profile"})
    EXPECT_TRUE(j["nu_estimates"].contains(k)) << k;
  EXPECT_EQ(j["nu_estimates"]["bulk_creep"]["n_profiles"].get<int>(), 1);
  EXPECT_NEAR(j["nu_estimates"]["bulk_creep"]["value"].get<double>() / 8.08, 1.0, 5e-3);
  EXPECT_TRUE(j["nu"]["value"].is_number()) << j["nu"].dump();
  EXPECT_EQ(j["options"]["rheology_given"], (dir / "rheology.toml").string());
  EXPECT_TRUE(fs::exists(out / "local_rates" / "frictional_Y0.800.csv"));
  EXPECT_NE(r.out.find("nu[bulk_creep"), std::string::npos) << r.out;
}

void expect_cal_input_error(const std::string& args, const std::vector<std::string>& needles);

// Uniform shear (no buffers): straight bulk profiles, one mu(I) point each from the slope, no
// relaxation length. --mu-only fits the law alone; without it the missing nu is an input error
// that names the option.
TEST(CalibrateCli, MuOnlyFitsUniformShearProfilesWithoutNu) {
  const fs::path dir = scratch("uniform");
  fs::create_directories(dir);
  const double mu_c = 0.094, b = 0.518, alpha = 0.5;  // the paper's frictionless law
  std::string inputs;
  int k = 0;
  for (double I : {1e-3, 3e-3, 1e-2, 3e-2, 1e-1}) {
    const fs::path f = dir / ("u" + std::to_string(k++) + ".csv");
    std::ofstream csv(f);
    csv << std::setprecision(17) << "z,u_x,u_x_err\n";
    for (int i = -44; i <= 44; ++i) csv << 0.5 * i << "," << I * 0.5 * i << ",1e-6\n";  // P_b = 1: gd = I
    std::ofstream(f.string() + ".meta.toml")
        << std::setprecision(17) << "tau = " << mu_c + b * std::pow(I, alpha)
        << "\nP_b = 1\nH = 45\nDelta = 5\n";
    inputs += " " + f.string();
  }
  const fs::path out = scratch("cal-mu-only");
  fs::create_directories(out);
  std::ofstream(out / "rheology.toml") << "[rheology]\nnu = 1\n";  // stale, from an earlier calibration
  const RunResult r = run("calibrate" + inputs + " --mu-only --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  EXPECT_NEAR(j["mu_c"]["value"].get<double>(), mu_c, 1e-6);
  EXPECT_NEAR(j["b"]["value"].get<double>(), b, 1e-6);
  EXPECT_NEAR(j["alpha"]["value"].get<double>(), alpha, 1e-6);
  EXPECT_TRUE(j["nu"]["value"].is_null());
  EXPECT_EQ(j["mu_fit"]["points"].get<int>(), 5);
  EXPECT_FALSE(fs::exists(out / "rheology.toml")) << "a law without nu is not a rheology";
  EXPECT_NE(r.out.find("nu           = none"), std::string::npos) << r.out;

  expect_cal_input_error(inputs.substr(1) + " --no-nonlinear", {"usable for nu", "--mu-only"});

  // A slow run whose mu came out a little below mu_c (noise near the yield point): the default
  // selection sets it aside as a bulk below yield; --all-flowing keeps it.
  const fs::path slow = dir / "slow.csv";
  {
    std::ofstream csv(slow);
    csv << std::setprecision(17) << "z,u_x,u_x_err\n";
    for (int i = -44; i <= 44; ++i) csv << 0.5 * i << "," << 1e-4 * 0.5 * i << ",1e-6\n";
    std::ofstream(slow.string() + ".meta.toml") << "tau = 0.093\nP_b = 1\nH = 45\nDelta = 5\n";
  }
  for (const bool all : {false, true}) {
    const fs::path o = scratch(all ? "cal-all" : "cal-selected");
    const RunResult s = run("calibrate" + inputs + " " + slow.string() + " --mu-only --no-plot -q -o " +
                            o.string() + (all ? " --all-flowing" : ""));
    ASSERT_EQ(s.code, 0) << s.err;
    const auto js = nlohmann::json::parse(slurp(o / "calibration.json"));
    EXPECT_EQ(js["mu_fit"]["points"].get<int>(), all ? 6 : 5);
    EXPECT_EQ(js["options"]["all_flowing"].get<bool>(), all);
  }
  // With the non-local fit on, nu is looked for there too (uniform profiles do not pin it).
  const RunResult d = run("calibrate" + inputs + " --no-plot -o " + scratch("cal-nu").string());
  EXPECT_EQ(d.code, 3) << d.err;
  EXPECT_NE(d.err.find("--mu-only"), std::string::npos) << d.err;
}

void expect_cal_input_error(const std::string& args, const std::vector<std::string>& needles) {
  const fs::path out = scratch("cal-bad");
  const RunResult r = run("calibrate " + args + " -o " + out.string());
  EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
  for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << n << " not in: " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out)) << "output written for bad input: " << args;
}

TEST(CalibrateCli, BadInputExitsTwoWithOneLineAndNoOutput) {
  const fs::path dir = scratch("bad-inputs");
  fs::create_directories(dir);
  std::ofstream(dir / "p.csv") << "z,u_x\n-1,-1\n0,0\n1,1\n";
  std::ofstream(dir / "p.csv.meta.toml") << "P_b = 1\nH = 2\nDelta = 1\n";
  expect_cal_input_error((dir / "p.csv").string(), {"p.csv.meta.toml", "tau"});
  std::ofstream(dir / "q.csv") << "z,v\n-1,-1\n0,0\n1,1\n";
  std::ofstream(dir / "q.csv.meta.toml") << "tau = 0.3\nP_b = 1\nH = 2\nDelta = 1\n";
  expect_cal_input_error((dir / "q.csv").string(), {"q.csv", "u_x"});
  expect_cal_input_error((dir / "missing.dat").string(), {"missing.dat"});
  expect_cal_input_error(kSynthetic + " --alpha -1", {"--alpha"});
  expect_cal_input_error("", {"inputs"});
  // --rheology: a file that is not a complete power law names the key; a missing file its path.
  std::ofstream(dir / "no_b.toml") << "[rheology]\nmu_c = 0.267\nalpha = 1\nnu = 5\n";
  expect_cal_input_error(kSynthetic + " --rheology " + (dir / "no_b.toml").string(), {"rheology.b"});
  std::ofstream(dir / "typo.toml") << "[rheology]\nmu_c = 0.267\nb = 1\nalpha = 1\nnu = 5\nalpa = 1\n";
  expect_cal_input_error(kSynthetic + " --rheology " + (dir / "typo.toml").string(), {"alpa"});
  std::ofstream(dir / "jop.toml") << "[rheology]\nlaw = \"jop\"\nmu_s = 0.2\nmu_2 = 0.6\nI_0 = 0.3\nnu = 5\n";
  expect_cal_input_error(kSynthetic + " --rheology " + (dir / "jop.toml").string(),
                         {"rheology.law", "power"});
  expect_cal_input_error(kSynthetic + " --rheology " + (dir / "absent.toml").string(), {"absent.toml"});
  expect_cal_input_error(kSynthetic + " --bulk-margin -1", {"--bulk-margin"});
  expect_cal_input_error(kSynthetic + " --nu-estimator best", {"--nu-estimator"});
  expect_cal_input_error(kSynthetic + " --model ngf --alpha 0.5", {"--alpha 0.5", "alpha = 1"});
  expect_cal_input_error(kSynthetic + " --model nfg", {"--model"});
  expect_cal_input_error(kSynthetic + " --model both --mu-only", {"--mu-only"});
  std::ofstream(dir / "ngf.toml") << "[rheology]\nmodel = \"ngf\"\nA = 0.48\nmu_s = 0.38\nb = 0.94\n";
  expect_cal_input_error(kSynthetic + " --rheology " + (dir / "ngf.toml").string(),
                         {"ngf.toml", "rheology.model"});
}

}  // namespace
