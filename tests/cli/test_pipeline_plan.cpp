// `nlrheo pipeline --plan` (issue 15): the job lines it writes, run one by one as a scheduler
// would, give the same run folders as the pipeline's own DEM stage, bit for bit, and the
// follow-up pipeline call reuses every one of them.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using nlrheo::test_cli::scratch;
using nlrheo::test_cli::slurp;

int shell(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Everything but the first line (the program's version and revision) of a run's text output.
std::string body(const fs::path& p) {
  const std::string s = slurp(p);
  return s.substr(s.find('\n') + 1);
}

TEST(PipelinePlan, JobLinesGiveThePipelinesOwnRunsAndAreReused) {
  const fs::path dir = scratch("campaign");
  fs::create_directories(dir);
  const std::string tiny = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/dem_tiny.toml";
  // The output folder has a space in it: the job lines quote every word.
  std::ofstream(dir / "c.toml")
      << "[campaign]\ntitle = \"plan\"\nset = [\"run.t_transient=2\", \"run.t_average=2\", "
         "\"measure.blocks=2\", \"run.checkpoint_every=0\"]\n"
         "[[group]]\nname = \"study\"\nscene = \""
      << tiny
      << "\"\ncalibrate = false\n"
         "runs = [ { name = \"kn1e3\", set = [\"dem.kn_over_P=1e3\"] },"
         " { name = \"kn1e4\", set = [\"dem.kn_over_P=1e4\"] } ]\n";
  const std::string bin = NLRHEO_BINARY, campaign = (dir / "c.toml").string();
  const fs::path planned = dir / "planned out", direct = dir / "direct";

  ASSERT_EQ(shell(bin + " pipeline " + campaign + " -o '" + planned.string() + "' --plan -q --no-plot"), 0);
  EXPECT_FALSE(fs::exists(planned / "study" / "kn1e3" / "run.json")) << "--plan ran a DEM job";
  std::vector<std::string> lines;
  {
    std::istringstream in(slurp(planned / "jobs.txt"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), 2u);
  for (const auto& l : lines) {
    EXPECT_EQ(l.rfind("'" + bin + "' dem ", 0), 0u) << l;  // the binary itself, by absolute path
    EXPECT_NE(l.find("--set 'run.t_average=2'"), std::string::npos) << l;
    EXPECT_EQ(shell("cd / && " + l + " --no-plot >/dev/null 2>&1"), 0) << l;  // from any folder
  }

  const std::string log = (dir / "log.txt").string();
  ASSERT_EQ(shell(bin + " pipeline " + campaign + " -o '" + planned.string() + "' --no-plot 2>" + log), 0);
  EXPECT_NE(slurp(log).find("2 runs; 2 already complete"), std::string::npos) << slurp(log);
  ASSERT_EQ(shell(bin + " pipeline " + campaign + " -o " + direct.string() + " -q --no-plot"), 0);
  for (const char* run : {"kn1e3", "kn1e4"})
    for (const char* f : {"profiles.csv", "profiles_blocks.csv", "final.data"}) {
      const fs::path a = planned / "study" / run / f, b = direct / "study" / run / f;
      ASSERT_TRUE(fs::exists(a) && fs::exists(b)) << a << " " << b;
      EXPECT_EQ(body(a), body(b)) << run << "/" << f << " differs between the job line and the pipeline";
    }

  // Once everything is done, the plan is empty.
  ASSERT_EQ(shell(bin + " pipeline " + campaign + " -o '" + planned.string() + "' --plan -q --no-plot"), 0);
  EXPECT_EQ(slurp(planned / "jobs.txt"), "");
}

}  // namespace
