// mu_c side by side (issue 30 item 3) as a user meets it: an incline group's `mu_c_table` key
// makes the pipeline write <group>/mu_c_table.json and a report section, from the committed
// calibrations and the group's own threshold fit (committed incline runs, reused: no DEM step);
// and uniform-shear runs (buffer.g = 0) calibrate without the "buffers' forcing" warning, which
// the same runs with a forcing still get.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp

const std::string kSrc = NLRHEO_SOURCE_DIR;

// The committed incline campaign's settings (data/campaigns/incline.toml), so that its runs copied
// into the output are reused, two thicknesses bracketed by two angles each.
std::string incline_campaign(const std::string& mu_c_table) {
  return "[campaign]\nset = [\"incline.L_x=40\", \"incline.theta_start=27\", \"incline.t_start=25\", "
         "\"run.t_transient=225\", \"run.t_average=275\", \"run.sample_every=0.5\", "
         "\"incline.stop_time=50\", "
         "\"measure.blocks=10\", \"run.checkpoint_every=100\"]\n[[group]]\nname = \"incline\"\nscene = \"" +
         kSrc + "/data/scenes/dem_incline.toml\"\n" + mu_c_table +
         "runs = [\n  { name = \"h8_t18\", set = [\"incline.h=8\", \"incline.theta=18\"] },\n"
         "  { name = \"h8_t19\", set = [\"incline.h=8\", \"incline.theta=19\"] },\n"
         "  { name = \"h12_t17\", set = [\"incline.h=12\", \"incline.theta=17\"] },\n"
         "  { name = \"h12_t18\", set = [\"incline.h=12\", \"incline.theta=18\"] },\n]\n";
}

const std::string kUniform = kSrc + "/data/calibration/uniform_shear/frictional/calibration/calibration.json";
const std::string kUniform1 =
    kSrc + "/data/calibration/uniform_shear/frictional/calibration_alpha1/calibration.json";
const std::string kBuffered = kSrc + "/data/calibration/frictional/calibration/calibration.json";

nlohmann::json read(const fs::path& p) { return nlohmann::json::parse(slurp(p)); }

TEST(MuCTableCli, InclinePipelineTabulatesTheCalibrationsBesideItsThresholdFit) {
  const fs::path out = scratch("mu-c-table");
  fs::remove_all(out);
  fs::create_directories(out / "incline");
  for (const char* r : {"h8_t18", "h8_t19", "h12_t17", "h12_t18"})
    fs::copy(kSrc + "/data/calibration/incline/runs/" + r, out / "incline" / r, fs::copy_options::recursive);
  const fs::path c = scratch("c_mu_c_table.toml");
  std::ofstream(c) << incline_campaign(
      "mu_c_table = [\n  { label = \"uniform, free\", data = \"uniform\", calibration = \"" + kUniform +
      "\" },\n  { label = \"uniform, alpha 1\", data = \"uniform\", calibration = \"" + kUniform1 +
      "\" },\n  { label = \"buffered\", calibration = \"" + kBuffered + "\" },\n]\n");
  const RunResult r = run("pipeline " + c.string() + " -j 1 --no-plot -q -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(out / "incline" / "mu_c_table.json"));
  const auto t = read(out / "incline" / "mu_c_table.json");
  const auto study = read(out / "pipeline.json")["groups"][0]["study"];
  EXPECT_EQ(study["mu_c_table"]["rows"], t["rows"]) << "pipeline.json and mu_c_table.json differ";
  ASSERT_EQ(t["rows"].size(), 4u);
  ASSERT_EQ(t["data_sets"].size(), 2u);  // uniform (two rows), buffered; none for the threshold fit

  // Each mu(I) row against its calibration.json: mu_c, the I range and lowest point of its
  // in_mu_fit profiles, and its law at every data set's lowest I.
  const char* files[] = {kUniform.c_str(), kUniform1.c_str(), kBuffered.c_str()};
  for (int k = 0; k < 3; ++k) {
    const auto& row = t["rows"][k];
    const auto cal = read(files[k]);
    EXPECT_EQ(row["kind"], "mu_fit");
    EXPECT_DOUBLE_EQ(row["mu_c"]["value"].get<double>(), cal["mu_c"]["value"].get<double>());
    double lo = INFINITY, hi = 0;
    std::size_t n = 0;
    for (const auto& p : cal["profiles"])
      if (p["in_mu_fit"].get<bool>())
        lo = std::fmin(lo, p["I"].get<double>()), hi = std::fmax(hi, p["I"].get<double>()), ++n;
    EXPECT_EQ(row["fitted_points"], n);
    EXPECT_DOUBLE_EQ(row["I_range"][0].get<double>(), lo);
    EXPECT_DOUBLE_EQ(row["I_range"][1].get<double>(), hi);
    const double mu_c = cal["mu_c"]["value"], b = cal["b"]["value"], alpha = cal["alpha"]["value"];
    ASSERT_EQ(row["mu_at_lowest_I"].size(), 2u);
    for (const auto& a : row["mu_at_lowest_I"])
      EXPECT_NEAR(a["value"].get<double>(), mu_c + b * std::pow(a["I"].get<double>(), alpha), 1e-12)
          << a.dump();
  }
  EXPECT_EQ(t["rows"][0]["lowest_I_measured"], t["rows"][1]["lowest_I_measured"]);  // the same runs
  // The threshold row is the group's own fit, a lower bound at every I.
  const auto& th = t["rows"][3];
  EXPECT_EQ(th["kind"], "threshold_fit");
  EXPECT_DOUBLE_EQ(th["mu_c"]["value"].get<double>(),
                   study["threshold_fit"]["gradient"]["mu_c"]["value"].get<double>());
  EXPECT_EQ(th["h_range"]["brackets"], 2);
  EXPECT_TRUE(th["I_range"].is_null());
  for (const auto& a : th["mu_at_lowest_I"]) EXPECT_EQ(a["bound"], "lower");

  const std::string report = slurp(out / "report.md");
  EXPECT_NE(report.find("mu_c side by side"), std::string::npos);
  for (const char* label :
       {"| uniform, free |", "| uniform, alpha 1 |", "| buffered |", "| incline, stopping angles |"})
    EXPECT_NE(report.find(label), std::string::npos) << label;
}

TEST(MuCTableCli, BadMuCTableKeysExitTwoNamingTheKey) {
  for (const auto& [table, needle] :
       {std::pair{std::string("mu_c_table = [\"x.json\"]\n"), std::string("mu_c_table")},
        std::pair{std::string(
                      "mu_c_table = [{ label = \"a\", calibration = \"/nonexistent/calibration.json\" }]\n"),
                  std::string("mu_c_table.calibration")},
        std::pair{"mu_c_table = [{ calibration = \"" + kUniform + "\" }]\n", std::string("mu_c_table.label")},
        std::pair{"mu_c_table = [{ label = \"a\", calibration = \"" + kUniform + "\", colour = 1 }]\n",
                  std::string("mu_c_table.colour")},
        std::pair{"mu_c_table = [{ label = \"a\", calibration = \"" + kUniform +
                      "\" }, { label = \"a\", calibration = \"" + kUniform1 + "\" }]\n",
                  std::string("used twice")}}) {
    const fs::path c = scratch("c_mu_c_bad.toml");
    std::ofstream(c) << incline_campaign(table);
    const RunResult r = run("pipeline --plan " + c.string() + " -o " + scratch("mu-c-bad").string());
    EXPECT_EQ(r.code, 2) << table << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << table << r.err;
  }
  // Not an incline group: refused, naming the key.
  const fs::path c = scratch("c_mu_c_shear.toml");
  std::ofstream(c) << "[[group]]\nname = \"g\"\nscene = \"" << kSrc
                   << "/data/scenes/dem_tiny.toml\"\nmu_c_table = [{ label = \"a\", calibration = \""
                   << kUniform << "\" }]\nruns = [ { name = \"r\" } ]\n";
  const RunResult r = run("pipeline --plan " + c.string() + " -o " + scratch("mu-c-bad").string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("mu_c_table"), std::string::npos) << r.err;
}

// Uniform shear has no buffer forcing (run.json scene.buffer.g = 0): its "nonlinear" flags do not
// make mu(I) biased by a forcing, so there is no such warning; the same runs marked as forced get it.
TEST(MuCTableCli, UniformShearMuOnlyHasNoBufferForcingWarning) {
  const std::string runs = kSrc + "/data/calibration/uniform_shear/frictional/runs";
  const fs::path out = scratch("uniform-mu-only");
  fs::remove_all(out);
  const RunResult r = run("calibrate " + runs + "/* --mu-only --all-flowing --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("buffers' forcing"), std::string::npos) << r.err;
  const auto j = read(out / "calibration.json");
  EXPECT_TRUE(j["mu_fit"]["biased_points"].empty()) << j["mu_fit"].dump();
  for (const auto& w : j["warnings"])
    EXPECT_EQ(w.get<std::string>().find("buffers' forcing"), std::string::npos) << w;

  const fs::path forced = scratch("uniform-forced");
  fs::remove_all(forced);
  fs::copy(runs, forced, fs::copy_options::recursive);
  for (const auto& e : fs::directory_iterator(forced)) {
    auto rj = read(e.path() / "run.json");
    rj["scene"]["buffer"]["g"] = 0.083;
    std::ofstream(e.path() / "run.json") << rj.dump();
  }
  const fs::path out2 = scratch("uniform-forced-cal");
  fs::remove_all(out2);
  const RunResult f =
      run("calibrate " + forced.string() + "/* --mu-only --all-flowing --no-plot -o " + out2.string());
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_NE(f.err.find("buffers' forcing"), std::string::npos) << f.err;
  EXPECT_EQ(read(out2 / "calibration.json")["mu_fit"]["biased_points"].size(), 6u);
}

}  // namespace
