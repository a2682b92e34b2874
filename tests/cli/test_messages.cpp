// Issue 28, "messages and exit codes": what a new user's slips print. A misspelt required key is a
// typo naming both spellings, an unknown key gets a suggestion from the scene's own keys, -o naming a
// file is bad input, a size beyond the machine is refused up front with its estimate, and values
// print as given (0.2, not -0.20000000000000001), a sweep names the value it fails at and the
// console shows a degenerate fit and says in words what calibrate could not determine. Each refusal: exit 2, one line, nothing written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using namespace nlrheo::test_cli;  // run, RunResult, scratch, slurp, expect_refused, BadInput

const std::string kScenes = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/";
const std::string kCell = kScenes + "shear_cell_frictional.toml";
const std::string kQuiet = " --no-plot -q";

/// The example scene with one line replaced (`from` must occur in it).
std::string scene_with(const std::string& name, const std::string& from, const std::string& to) {
  std::string text = slurp(kCell);
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  const fs::path p = scratch(name);
  std::ofstream(p) << text;
  return p.string();
}

TEST(Messages, MisspeltRequiredKeyIsATypoNamingBothSpellings) {
  const std::string yb = scene_with("yb.toml", "\nY_b = 0.9", "\nYb = 0.9");
  expect_refused("solve",
                 {{yb, "'cell.Yb' (" + yb + ":"},
                  {scene_with("rheolgy.toml", "[rheology]", "[rheolgy]"), "rheology.mu_c = (missing)"},
                  {scene_with("rheolgy2.toml", "[rheology]", "[rheolgy]"), "'rheolgy.mu_c'"}},
                 kQuiet);
  const RunResult r = run("solve " + scene_with("yb2.toml", "\nY_b = 0.9", "\nYb = 0.9") + " -o " +
                          scratch("yb-out").string() + kQuiet);
  EXPECT_NE(r.err.find("looks like a typo"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cell.Y_b"), std::string::npos) << r.err;

  // The same in a profile's metadata (`tauu` for `tau`).
  const fs::path dir = scratch("meta-typo");
  fs::create_directories(dir);
  std::ofstream(dir / "p.csv") << "z,u_x\n-1,0\n0,0.5\n1,1\n";
  std::ofstream(dir / "p.csv.meta.toml") << "tauu = 0.3\nP_b = 1\nH = 2\nDelta = 1\n";
  expect_refused("calibrate", {{(dir / "p.csv").string(), "'tauu'"}}, " --no-plot");
}

TEST(Messages, UnknownKeySuggestionsComeFromTheScenesOwnKeys) {
  // [cell] on an incline is another geometry's section: its keys are named, not grid.n.
  const std::string incline = kScenes + "incline.toml";
  expect_refused(
      "solve",
      {{incline + " --set cell.Y_b=0.9", "(geometry \"incline\") reads no [cell]; its own keys: incline."},
       {kCell + " --set gird.n=9", "did you mean 'grid.n'?"},
       {kCell + " --set cell.Yb=0.9", "did you mean 'cell.Y_b'?"}},
      kQuiet);
  const RunResult r = run("solve " + incline + " --set cell.Y_b=0.9 -o " + scratch("inc").string() + kQuiet);
  EXPECT_EQ(r.err.find("grid.n"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.rfind("nlrheo: error: unknown key 'cell.Y_b' (given by --set", 0), 0u) << r.err;
}

TEST(Messages, OutputNamingAFileIsBadInput) {
  const fs::path file = scratch("a-file");
  std::ofstream(file) << "not a folder\n";
  const std::string synthetic = std::string(NLRHEO_SOURCE_DIR) + "/data/calibration/synthetic/*";
  const std::vector<std::string> commands = {"solve " + kCell,
                                             "sweep " + kCell + " --param cell.Y_b --values 0.8,0.9",
                                             "calibrate " + synthetic, "dem " + kScenes + "dem_tiny.toml"};
  for (const std::string& c : commands)
    for (const fs::path& out : {file, file / "sub"}) {
      SCOPED_TRACE(c + " -o " + out.string());
      const RunResult r = run(c + " -o " + out.string() + kQuiet);
      EXPECT_EQ(r.code, 2) << r.err;
      EXPECT_NE(r.err.find("is a file, not a folder"), std::string::npos) << r.err;
      EXPECT_EQ(slurp(file), "not a folder\n");
    }
}

TEST(Messages, SizesBeyondTheMemoryAreRefusedWithTheEstimate) {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer reserves terabytes of address space for its shadow memory, which no program
  // gets under ulimit -v (the sanitizer build's binary aborts before main).
  GTEST_SKIP() << "ulimit -v cannot run an AddressSanitizer build";
#endif
  // Under a 4 GB limit on the process (ulimit -v): any machine refuses these as this one would
  // refuse them for its own memory, instead of std::bad_alloc or the OOM killer.
  auto limited = [](const std::string& args) {
    const fs::path o = scratch("limited.out"), e = scratch("limited.err");
    const std::string cmd = "ulimit -v 4000000; " + std::string(NLRHEO_BINARY) + " " + args + " >" +
                            o.string() + " 2>" + e.string();
    const int status = std::system(("sh -c '" + cmd + "'").c_str());
    return RunResult{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(o), slurp(e)};
  };
  const fs::path out = scratch("huge");
  for (const std::string& args :
       {"solve " + kCell + " --set grid.n=100000000",
        "sweep " + kCell +
            " --param cell.Y_b --from 1.1 --to 1.3 "
            "--steps 100000000",
        "sweep " + kCell + " --param cell.Y_b --values 1.1,1.2 --set grid.n=100000000",
        "solve " + kScenes + "field2d_shear_band.toml --set grid.n_x=32768 --set grid.n_z=32768",
        "solve " + kScenes + "split_bottom.toml --set grid.n_r=8192 --set grid.n_z=8192"}) {
    SCOPED_TRACE(args);
    const RunResult r = limited(args + " -o " + out.string() + kQuiet);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(": needs about "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" GB of memory this process can have"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(Messages, ValuesPrintAsGivenAndParamIsNamed) {
  // 0.1 + (-0.6) * 0.5 is -0.19999999999999998 in floating point; the user means -0.2.
  expect_refused("sweep",
                 {{kCell + " --param rheology.alpha --from 0.1 --to -0.5 --steps 3",
                   "rheology.alpha = -0.2: must be > 0 (--param)"},
                  {kCell + " --param cell.Yb --from 0.8 --to 0.9 --steps 2",
                   "error: unknown key 'cell.Yb' (given by --param"}},
                 kQuiet);
  expect_refused("solve", {{kCell + " --set rheology.alpha=-0.3", "rheology.alpha = -0.3: must be > 0"}},
                 kQuiet);
}

TEST(Messages, ASweepThatFailsAtOneValueSaysWhich) {
  // P_w = 0.9 puts Y = 1 at the local walls (Y_b = 0.9): that value, not the scene, is refused.
  expect_refused("sweep",
                 {{kCell + " --param cell.P_w --from 0.3 --to 1.2 --steps 4",
                   "error: at cell.P_w = 0.9 (value 3 of 4): boundary.bottom.type"}},
                 kQuiet);
}

TEST(Messages, TheConsoleShowsADegenerateBulkFit) {
  // Y_b = 0.999, P_w = 0.99: the sinh fit's l = 23.4 exceeds H/2 = 22.5 (summary.json flags it).
  const RunResult r = run("solve " + kCell + " --set cell.Y_b=0.999 --set cell.P_w=0.99 --no-plot -o " +
                          scratch("degenerate").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("[degenerate: ell > H/2"), std::string::npos) << r.out;
}

TEST(Messages, CalibrateSaysInWordsWhatIsNotDetermined) {
  // The README's example: above yield its walls inject no relaxation, so whole_profile has no nu.
  const std::string synthetic = std::string(NLRHEO_SOURCE_DIR) + "/data/calibration/synthetic/*";
  const RunResult r = run("calibrate " + synthetic + " --no-plot -o " + scratch("cal-words").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("- +- -"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nu_nonlinear: no estimate"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nu[whole_profile]: no estimate"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("does not move the model at all"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("by 0 of the data's spread"), std::string::npos) << r.out;
}

}  // namespace
