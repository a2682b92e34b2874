// Outputs that go back in (issue 28): `nlrheo solve` writes profile.meta.toml beside profile.csv,
// so solved shear cells calibrate with `nlrheo calibrate` and its default options and nothing
// written by hand; and `nlrheo predict LAW INPUT...`, the pipeline's prediction step on its own
// (docs/outputs.md#predict).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"
#include "nlrheo/io/output.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp, expect_refused

constexpr double kMuC = 0.267, kB = 1.148, kAlpha = 1.0, kNu = 8.08;  // the paper's frictional law
/// The paper's frictional law with the given nu, as a rheology table.
std::string law_toml(double nu) {
  return fmt::format("[rheology]\nlaw = \"power\"\nmu_c = {}\nb = {}\nalpha = {}\nnu = {}\n", kMuC, kB,
                     kAlpha, nu);
}

std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  return line;
}

/// Six cells of the paper's frictional law solved by `nlrheo solve` (P_w = 0.5: the buffers drive
/// the bulk edge far from linear response), each in its own folder ROOT/Y<Y_b>; solved once.
class SolvedCells : public ::testing::Test {
 protected:
  static fs::path root() {
    static const fs::path r = [] {
      const fs::path dir = scratch("predict-cells");
      const std::string scene = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/shear_cell_frictional.toml";
      for (double Y_b : {0.7, 0.8, 0.9, 1.1, 1.2, 1.3}) {
        const RunResult s =
            run(fmt::format("solve {} --set cell.Y_b={} --set cell.P_w=0.5 --no-plot -q -o {}", scene, Y_b,
                            (dir / fmt::format("Y{:.1f}", Y_b)).string()));
        EXPECT_EQ(s.code, 0) << s.err;
      }
      return dir;
    }();
    return r;
  }
};

TEST_F(SolvedCells, SolveWritesMetadataAndAHeaderFirstProfile) {
  const fs::path cell = root() / "Y1.1";
  EXPECT_EQ(first_line(cell / "profile.csv"), "z,P,Y,I,gamma_dot,u");
  const std::string meta = slurp(cell / "profile.meta.toml");
  for (const char* key :
       {"file = \"profile.csv\"", "velocity_column = \"u\"", "H = 45", "Delta = 5", "P_w = 0.5", "P_b = 1"})
    EXPECT_NE(meta.find(key), std::string::npos) << key << " not in:\n" << meta;
  // tau is the solve's: Y_b mu_c P_b.
  const auto s = nlohmann::json::parse(slurp(cell / "summary.json"));
  EXPECT_NEAR(s["tau"].get<double>(), 1.1 * kMuC, 1e-12);
  EXPECT_NE(meta.find(fmt::format("tau = {:.17g}", s["tau"].get<double>())), std::string::npos) << meta;
  // Other geometries have no metadata: calibrate's forward model is the shear cell.
  const fs::path slab = scratch("predict-slab");
  ASSERT_EQ(
      run(fmt::format("solve {}/data/scenes/slab.toml --no-plot -q -o {}", NLRHEO_SOURCE_DIR, slab.string()))
          .code,
      0);
  EXPECT_TRUE(fs::exists(slab / "profile.csv"));
  EXPECT_FALSE(fs::exists(slab / "profile.meta.toml"));
}

// The round trip of the issue: solved profiles back into calibrate with its default options and
// no metadata written by hand recover the law they were solved with.
TEST_F(SolvedCells, SolvedProfilesCalibrateBackToTheirLaw) {
  const fs::path out = scratch("predict-roundtrip-cal");
  const RunResult r =
      run(fmt::format("calibrate {}/*/profile.csv --no-plot -o {}", root().string(), out.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(out / "calibration.json"));
  ASSERT_EQ(j["profiles"].size(), 6u);
  auto relative = [&](const char* k, double exact) { return j[k]["value"].get<double>() / exact - 1; };
  // As tests/cli/test_calibrate_defaults.cpp (hand-written metadata there): the forward model
  // solves the profiles' own law, recovered to 3e-9 relative (measured); 1e-6 leaves room for
  // another platform's rounding, none for a wrong law (the old default was 18 % off in mu_c).
  EXPECT_NEAR(relative("mu_c", kMuC), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("b", kB), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("alpha", kAlpha), 0, 1e-6) << r.out;
  EXPECT_NEAR(relative("nu", kNu), 0, 1e-6) << r.out;

  // The folders themselves are inputs too, and a folder with its own profile.csv counts once
  // (the law given: nu alone needs as few as one profile).
  const fs::path law = scratch("predict-roundtrip-law.toml");
  std::ofstream(law) << law_toml(kNu);
  const fs::path out2 = scratch("predict-roundtrip-dirs");
  const RunResult d =
      run(fmt::format("calibrate {0}/Y0.8 {0}/Y1.2 {0}/Y1.2/profile.csv {0}/Y1.3/profile.meta.toml "
                      "--rheology {1} --no-plot -q -o {2}",
                      root().string(), law.string(), out2.string()));
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(out2 / "calibration.json"))["profiles"].size(), 3u);
}

TEST_F(SolvedCells, PredictPutsEachProfileBesideItsModel) {
  const fs::path law = scratch("predict-law.toml");
  std::ofstream(law) << law_toml(kNu);
  const fs::path out = scratch("predict-exact");
  const RunResult r = run(fmt::format("predict {0} {1}/Y1.1 {1}/Y1.3/profile.csv {1}/Y0.8 -o {2}",
                                      law.string(), root().string(), out.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"Y1.1.csv", "Y1.3.csv", "Y0.8.csv", "misfit.csv", "summary.json", "predictions.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_EQ(first_line(out / "Y1.1.csv"), "z,u_dem,u_model,residual,compared");
  EXPECT_EQ(
      first_line(out / "misfit.csv"),
      "profile,status,Y_b,tau,points,rms_u,chi2_per_point,chi2_per_point_edge,delta_u_dem,delta_u_model");
  const std::string table = slurp(out / "misfit.csv");
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 4) << table;
  // The printed table names every profile.
  for (const char* name : {"Y1.1", "Y1.3", "Y0.8"}) EXPECT_NE(r.out.find(name), std::string::npos) << r.out;

  const auto s = nlohmann::json::parse(slurp(out / "summary.json"));
  ASSERT_EQ(s["profiles"].size(), 3u);
  EXPECT_EQ(s["rheology"]["law"]["nu"].get<double>(), kNu);
  for (const auto& row : s["profiles"]) {
    ASSERT_EQ(row["status"], "flowing") << row.dump();
    // The law the profiles were solved with predicts them to the two grids' interpolation error.
    EXPECT_LT(row["rms_u"].get<double>(), 1e-4 * std::fabs(row["delta_u_dem"].get<double>())) << row.dump();
    EXPECT_NEAR(row["Y_b"].get<double>(), std::stod(row["run"].get<std::string>().substr(1)), 1e-9);
  }

  // Another nu misses them: the misfit sees the law.
  std::ofstream(law) << law_toml(kNu / 2);
  const fs::path wrong = scratch("predict-wrong");
  ASSERT_EQ(
      run(fmt::format("predict {} {}/Y1.1 --no-plot -q -o {}", law.string(), root().string(), wrong.string()))
          .code,
      0);
  const auto w = nlohmann::json::parse(slurp(wrong / "summary.json"));
  EXPECT_GT(w["profiles"][0]["rms_u"].get<double>(), 100 * s["profiles"][0]["rms_u"].get<double>())
      << w.dump();
  EXPECT_FALSE(fs::exists(wrong / "predictions.png"));
}

// The calibration.json that calibrate writes is a law for predict too.
TEST_F(SolvedCells, PredictTakesCalibrationJson) {
  const fs::path cal = scratch("predict-cal");
  ASSERT_EQ(
      run(fmt::format("calibrate {0}/Y* --no-nonlinear --no-plot -q -o {1}", root().string(), cal.string()))
          .code,
      0);
  const fs::path out = scratch("predict-from-json");
  const RunResult r = run(fmt::format("predict {}/calibration.json {}/Y1.2 --no-plot -o {}", cal.string(),
                                      root().string(), out.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(slurp(out / "summary.json"));
  const auto c = nlohmann::json::parse(slurp(cal / "calibration.json"));
  EXPECT_EQ(s["rheology"]["kind"], "calibration.json");
  EXPECT_EQ(s["rheology"]["law"]["nu"].get<double>(), c["nu"]["value"].get<double>());
  EXPECT_EQ(s["profiles"][0]["status"], "flowing");
}

TEST_F(SolvedCells, PredictRefusesBadInput) {
  const fs::path law = scratch("predict-law-ok.toml");
  std::ofstream(law) << law_toml(kNu);
  const fs::path typo = scratch("predict-law-typo.toml");
  std::ofstream(typo) << "[rheology]\nlaw = \"power\"\nmu_c = 0.267\nb = 1.148\nalpha = 1.0\nnuu = 8\n";
  const fs::path scene = fs::path(NLRHEO_SOURCE_DIR) / "data/scenes/shear_cell_frictional.toml";
  const fs::path bad_json = scratch("predict-bad.json");
  std::ofstream(bad_json) << "{\"mu_c\": 1}";
  const fs::path no_meta = scratch("predict-no-meta.csv");
  std::ofstream(no_meta) << "z,u_x\n0,0\n1,1\n2,2\n";
  const std::string cell = (root() / "Y1.1").string();
  expect_refused("predict", {
                                {scratch("predict-none.toml").string() + " " + cell, "no such file"},
                                {typo.string() + " " + cell, "nuu"},
                                {scene.string() + " " + cell, "unknown key"},
                                {bad_json.string() + " " + cell, "calibration.json"},
                                {law.string() + " " + no_meta.string(), "no metadata file"},
                                {law.string() + " " + cell + " --wall-exclusion -1", "--wall-exclusion"},
                                {law.string() + " " + cell + " --wall-exclusion 40", "need at least 2"},
                            });
}

}  // namespace

// predict is the pipeline's prediction step: on the committed frictional campaign, with the
// group's calibration.json (whose wall exclusion, 7 d, it takes by default), it repeats the
// committed predictions/<run>.csv (measured: identical to the 17 digits written; 1e-9 of the
// velocity span leaves room for another platform's rounding).
TEST(PredictCli, RepeatsThePipelinesCommittedPredictions) {
  const fs::path group = fs::path(NLRHEO_SOURCE_DIR) / "data/calibration/frictional";
  const fs::path out = scratch("predict-campaign");
  const char* runs[] = {"Yb0.8", "Yb1.2_s2"};
  const RunResult r = run(
      fmt::format("predict {0}/calibration/calibration.json {0}/runs/{1} {0}/runs/{2} --no-plot -q -o {3}",
                  group.string(), runs[0], runs[1], out.string()));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name : runs) {
    SCOPED_TRACE(name);
    // The committed files predate header-first CSVs: read_csv skips their comment line.
    const auto committed = nlrheo::io::read_csv(group / "predictions" / (std::string(name) + ".csv"));
    const auto made = nlrheo::io::read_csv(out / (std::string(name) + ".csv"));
    auto column = [](const nlrheo::io::CsvTable& t, const std::string& c) {
      const auto it = std::find(t.names.begin(), t.names.end(), c);
      EXPECT_NE(it, t.names.end()) << c;
      return it == t.names.end() ? std::vector<double>() : t.columns[it - t.names.begin()];
    };
    const auto u = column(committed, "u_dem");
    const double span = *std::max_element(u.begin(), u.end()) - *std::min_element(u.begin(), u.end());
    for (const char* c : {"z", "u_dem", "compared", "u_model", "u_model_ngf"}) {
      const auto a = column(committed, c), b = column(made, c);
      ASSERT_EQ(a.size(), b.size()) << c;
      for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k], b[k], 1e-9 * span) << c << " row " << k;
    }
    const auto res = column(made, "residual"), um = column(made, "u_model"), ud = column(made, "u_dem");
    for (std::size_t k = 0; k < res.size(); ++k) EXPECT_DOUBLE_EQ(res[k], um[k] - ud[k]);
  }
}
