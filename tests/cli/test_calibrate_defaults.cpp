// `nlrheo calibrate` with its default options on exact profiles (issue 28, "wrong answers from
// defaults"): profiles that `nlrheo solve` makes with the paper's frictional law, in the paper's
// buffered cell (P_w = 0.5, so the buffers drive the bulk edge far from linear response), must
// calibrate back to that law. The old default (--nonlinear-fit nu) held mu(I) at the sinh-fit
// fit: 3 parameters on 4 points, one rate biased by the buffers, and returned mu_c = 0.218,
// alpha = 0.59, nu = 4.08 with tight errors, "converged".
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp

constexpr double kMuC = 0.267, kB = 1.148, kAlpha = 1.0, kNu = 8.08;  // the paper's frictional law
constexpr double kPw = 0.5;

/// The six cells: `nlrheo solve` of the frictional example scene at each Y_b with
/// P_w = 0.5, each profile.csv given the metadata calibrate reads. Returns the profile files.
std::vector<std::string> solved_cells(const fs::path& root) {
  const std::string scene = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/shear_cell_frictional.toml";
  std::vector<std::string> files;
  for (double Y_b : {0.7, 0.8, 0.9, 1.1, 1.2, 1.3}) {
    const fs::path dir = root / fmt::format("Y{:.1f}", Y_b);
    const RunResult s = run(fmt::format("solve {} --set cell.Y_b={} --set cell.P_w={} --no-plot -q -o {}",
                                        scene, Y_b, kPw, dir.string()));
    EXPECT_EQ(s.code, 0) << s.err;
    const fs::path csv = dir / "profile.csv";
    // tau = Y_b mu_c P_b; the analytic buffer pressure (P_b, P_w) as the solver used it.
    std::ofstream(csv.string() + ".meta.toml") << fmt::format(
        "tau = {:.17g}\nP_b = 1\nP_w = {}\nH = 45\nDelta = 5\nvelocity_column = \"u\"\n", Y_b * kMuC, kPw);
    files.push_back(csv.string());
  }
  return files;
}

TEST(CalibrateDefaults, ExactBufferedProfilesGiveBackTheLaw) {
  const fs::path root = scratch("defaults-cells");
  std::string inputs;
  for (const auto& f : solved_cells(root)) inputs += " " + f;
  const fs::path out = scratch("defaults-cal");
  const RunResult r = run("calibrate" + inputs + " --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  EXPECT_EQ(j["options"]["nonlinear"], "all") << "the default must fit the whole law";
  auto relative = [&](const char* k, double exact) { return j[k]["value"].get<double>() / exact - 1; };
  // The forward model solves the same law as the profiles' solve: it is recovered to 3e-9 relative
  // (measured); 1e-6 leaves room for another platform's rounding, none for a wrong law.
  EXPECT_NEAR(relative("mu_c", kMuC), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("b", kB), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("alpha", kAlpha), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("nu", kNu), 0, 1e-6) << r.out;
  EXPECT_TRUE(j["nu_nonlinear"]["converged"].get<bool>());
  EXPECT_EQ(j["nu"]["method"], "nonlinear") << j["nu"].dump();

  // The step-2 fit it started from is the one the issue met: flagged, in words, on the console
  // and in calibration.json, and its errors are not printed as if determined.
  const auto& mf = j["mu_fit"];
  EXPECT_LE(mf["dof"].get<int>(), 1) << mf.dump();
  EXPECT_FALSE(mf["determined"].get<bool>()) << mf.dump();
  EXPECT_NE(r.err.find("warning: mu(I) fit"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the top level is the whole-profile fit's"), std::string::npos) << r.err;
  EXPECT_EQ(mf["biased_points"].size(), 4u) << mf.dump();
}

// Asked for explicitly, the old default still runs, but the under-determined law it keeps is
// reported as such: a warning line, "determined": false, and no error where the fit has none.
TEST(CalibrateDefaults, HeldMuLawOnTooFewPointsIsFlaggedNotTight) {
  const fs::path root = scratch("defaults-cells-nu");
  std::string inputs;
  for (const auto& f : solved_cells(root)) inputs += " " + f;
  const fs::path out = scratch("defaults-cal-nu");
  const RunResult r = run("calibrate" + inputs + " --nonlinear-fit nu --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  EXPECT_GT(std::fabs(j["mu_c"]["value"].get<double>() - kMuC), 0.01) << "the issue's wrong law";
  EXPECT_FALSE(j["mu_fit"]["determined"].get<bool>());
  for (const char* k : {"mu_c", "b", "alpha"}) {
    EXPECT_TRUE(j[k]["error"].is_null()) << k << ": " << j[k].dump();
    EXPECT_TRUE(j[k]["not_determined"].is_string()) << k << ": " << j[k].dump();
  }
  bool warned = false;
  for (const auto& w : j["warnings"]) warned |= w.get<std::string>().find("mu(I) fit") != std::string::npos;
  EXPECT_TRUE(warned) << j["warnings"].dump();
  EXPECT_NE(r.err.find("warning: mu(I) fit"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("not determined"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("+- 0.0038"), std::string::npos)
      << "a tight error printed for an undetermined fit: " << r.out;
  // rheology.toml still gets written (the law is usable as a start) and says so.
  EXPECT_NE(slurp(out / "rheology.toml").find("not determined"), std::string::npos);
}

}  // namespace
