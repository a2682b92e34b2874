// The nlrheo program as a user meets it: exit codes, one-line messages, complete outputs.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp, expect_refused

const std::string kScene = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/shear_cell_frictional.toml";

fs::path write_scene(const std::string& name, const std::string& text) {
  const fs::path p = scratch(name);
  std::ofstream(p) << text;
  return p;
}

TEST(Cli, BadScenesExitTwoAndWriteNothing) {
  const std::vector<BadInput> cases = {
      {write_scene("typo.toml", slurp(kScene) + "\n[grid]\nnn = 5\n").string(), ""},
      {kScene + " --set rheology.nux=1", "unknown key 'rheology.nux'"},
      {kScene + " --set rheology.nu=-1", "rheology.nu = -1: must be >= 0"},
      {kScene + " --set rheology.alpha=0", "rheology.alpha = 0: must be > 0"},
      {kScene + " --set cell.P_w=2", "cell.P_w = 2: must be <= cell.P_b"},
      {kScene + " --set grid.n=2", "grid.n = 2: must be >= 3"},
      {kScene + " --set cell.Y_b=nan", "cell.Y_b = nan: must be finite"},
      {kScene + " --set solver.scheme=compact8",
       "must be one of \"compact4\", \"second_order\", \"compact6\""},
      {kScene + " --set solver.scheme=compact6 --set grid.n=5", "must be >= 7 for \"compact6\""},
      {"/nonexistent/scene.toml", "not found"},
      {"--no-such-option", ""},
  };
  expect_refused("solve", cases);
}

// NGF (rheology.model = "ngf"): A, mu_s, b > 0; a key of the other model is refused by name.
TEST(Cli, BadNgfInputExitsTwoNamingTheKey) {
  const std::string ngf = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/ngf_glass_beads.toml";
  const std::vector<BadInput> cases = {
      {ngf + " --set rheology.A=0", "rheology.A = 0: must be > 0"},
      {ngf + " --set rheology.A=-0.5", "rheology.A = -0.5: must be > 0"},
      {ngf + " --set rheology.mu_s=0", "rheology.mu_s = 0: must be > 0"},
      {ngf + " --set rheology.b=-1", "rheology.b = -1: must be > 0"},
      {ngf + " --set rheology.nu=8", "rheology.nu = 8: is a key of the gradient model"},
      {ngf + " --set rheology.mu_c=0.25", "rheology.mu_c = 0.25: is a key of the gradient model"},
      {ngf + " --set rheology.model=nfg", "rheology.model = \"nfg\": must be one of"},
      {ngf + " --set boundary.bottom.type=dirichlet --set boundary.bottom.I=0.5",
       "boundary.bottom.I = 0.5: is a gradient-model wall value"},
      {kScene + " --set rheology.A=0.5", "rheology.A = 0.5: is a key of the NGF model"},
      {kScene + " --set boundary.top.type=dirichlet --set boundary.top.g=0.5",
       "boundary.top.g = 0.5: is an NGF wall value"},
  };
  expect_refused("solve", cases);
}

TEST(Cli, NgfSolveWritesTheFluidity) {
  const fs::path out = scratch("out-ngf");
  const RunResult r = run("solve " + std::string(NLRHEO_SOURCE_DIR) +
                          "/data/scenes/ngf_glass_beads.toml --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(summary["status"], "flowing");
  EXPECT_EQ(summary["solver"]["method"], "ngf_direct");
  EXPECT_EQ(summary["scene"]["rheology"]["model"], "ngf");
  EXPECT_NE(slurp(out / "profile.csv").find("z,P,Y,I,gamma_dot,u,g\n"), std::string::npos);
}

TEST(Cli, DuplicateKeyIsASyntaxError) {
  expect_refused("solve", {{write_scene("dup.toml", slurp(kScene) + "\n[cell]\nH = 3\n").string(),
                            "TOML syntax error"}});
}

TEST(Cli, SolveWritesCompleteOutputs) {
  const fs::path out = scratch("out-good");
  const RunResult r = run("solve " + kScene + " --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(summary["status"], "flowing");
  EXPECT_GT(summary["wall_velocity"].get<double>(), 0);
  EXPECT_TRUE(summary["fit"].contains("ell"));
  EXPECT_TRUE(summary["fit"].contains("ell_err"));
  EXPECT_TRUE(summary["fit"].contains("gamma_dot_inf_err"));
  EXPECT_TRUE(summary["analytic"].contains("ell"));
  EXPECT_EQ(summary["scene"]["rheology"]["nu"], 8.08);
  EXPECT_TRUE(summary.contains("version"));
  EXPECT_TRUE(summary.contains("git_revision"));
  const std::string csv = slurp(out / "profile.csv");
  // Line 1 is the header (no comment lines: numpy and pandas read it as it is), then 2201 rows.
  EXPECT_EQ(csv.rfind("z,P,Y,I,gamma_dot,u\n", 0), 0u) << csv.substr(0, 200);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2202);
  EXPECT_EQ(summary["source"], kScene) << "what the comment line said is in summary.json";
}

TEST(Cli, EmbeddedDefaultSceneRunsWithoutAFile) {
  const fs::path out = scratch("out-default");
  const RunResult r = run("solve --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("embedded default"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out / "profile.csv"));
}

TEST(Cli, StaticIsAResultNotAFailure) {
  const fs::path out = scratch("out-static");
  const RunResult r = run(
      "solve " + kScene +
      " --no-plot --set boundary.bottom.type=neumann --set boundary.top.type=neumann --set cell.P_w=0.9 -o " +
      out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(summary["status"], "static");
  EXPECT_GT(summary["lambda_min"].get<double>(), 0);
}

TEST(Cli, NumericalFailureExitsThreeWithDiagnostics) {
  // One Newton iteration and no pseudo-time fallback cannot converge from the cold guess.
  const fs::path out = scratch("out-fail");
  const RunResult r =
      run("solve " + kScene + " --no-plot --set solver.max_iterations=1 --set solver.pseudo_time=never -o " +
          out.string());
  EXPECT_EQ(r.code, 3) << r.err;
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(summary["status"], "failed");
  EXPECT_FALSE(fs::exists(out / "profile.csv"));
  EXPECT_FALSE(summary["solver"]["residual_history"].empty());
}

}  // namespace

namespace {
TEST(Cli, SweepWritesOneRowPerValueAndRejectsBadValuesUpFront) {
  const fs::path out = scratch("out-sweep");
  const RunResult r =
      run("sweep " + kScene + " --param cell.Y_b --values 0.7,1.0,1.3 --set cell.P_w=0.4 --no-plot -o " +
          out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv = slurp(out / "sweep.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);  // header + 3 rows
  // Non-finite values are blank fields, never "nan"/"inf" (the header has "gamma_dot_inf").
  const std::string rows = csv.substr(csv.find('\n') + 1);
  EXPECT_EQ(rows.find("nan"), std::string::npos);
  EXPECT_EQ(rows.find("inf"), std::string::npos);
  const auto summary = nlohmann::json::parse(slurp(out / "sweep.json"));
  EXPECT_EQ(summary["rows"]["flowing"], 3);

  // A value outside the key's range fails before anything is written.
  const fs::path bad = scratch("out-sweep-bad");
  const RunResult e =
      run("sweep " + kScene + " --param rheology.nu --values 8,-1 --no-plot -o " + bad.string());
  EXPECT_EQ(e.code, 2) << e.err;
  EXPECT_NE(e.err.find("rheology.nu = -1: must be >= 0"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(bad));
  const RunResult k = run("sweep " + kScene + " --param cell.Yb --values 1 --no-plot -o " + bad.string());
  EXPECT_EQ(k.code, 2);
  EXPECT_NE(k.err.find("did you mean 'cell.Y_b'"), std::string::npos) << k.err;
}
}  // namespace

namespace {
TEST(Cli, Field2dScenesGoToThe2dSolver) {
  const fs::path out = scratch("out-2d");
  const std::string scene = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/field2d_shear_band.toml";
  const RunResult r =
      run("solve " + scene + " --no-plot --set grid.n_x=81 --set grid.n_z=40 -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "field.vtr"));
  EXPECT_TRUE(fs::exists(out / "field.csv"));
  EXPECT_EQ(nlohmann::json::parse(slurp(out / "summary.json"))["status"], "flowing");
  const RunResult bad =
      run("solve " + scene + " --no-plot --set field2d.L_xx=3 -o " + scratch("out-2d-bad").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("did you mean 'field2d.L_x'"), std::string::npos) << bad.err;
}
// The first 2D solve of the program starts it again with glibc's malloc tuned for PETSc's arrays
// (docs/numerics.md#huge-pages); the summary says which malloc solved, and the answer and the
// lines printed are the same with and without (nothing printed twice).
TEST(Cli, A2dSolveRestartsOnceWithMallocTunedForHugePages) {
  const char* kept = std::getenv("GLIBC_TUNABLES");
  const std::string saved = kept != nullptr ? kept : "";
  unsetenv("GLIBC_TUNABLES");
  const std::string scene = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/field2d_shear_band.toml";
  const std::string args = "solve " + scene + " --no-plot --set grid.n_x=81 --set grid.n_z=40 -o ";
  const fs::path tuned = scratch("out-2d-tuned"), plain = scratch("out-2d-plain");
  const RunResult a = run(args + tuned.string());
  setenv("NLRHEO_MALLOC_TUNING", "0", 1);
  const RunResult b = run(args + plain.string());
  unsetenv("NLRHEO_MALLOC_TUNING");
  if (kept != nullptr) setenv("GLIBC_TUNABLES", saved.c_str(), 1);
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(tuned / "summary.json"))["solver"]["malloc_huge_pages"], true);
  EXPECT_EQ(nlohmann::json::parse(slurp(plain / "summary.json"))["solver"]["malloc_huge_pages"], false);
  EXPECT_EQ(slurp(tuned / "field.csv"), slurp(plain / "field.csv"));
  auto lines = [](const std::string& text) { return std::count(text.begin(), text.end(), '\n'); };
  EXPECT_EQ(lines(a.out), lines(b.out)) << a.out << "---\n" << b.out;
  EXPECT_EQ(lines(a.err), lines(b.err)) << a.err << "---\n" << b.err;
}

}  // namespace
