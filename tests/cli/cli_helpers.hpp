#pragma once
// Shared by the cli tests: a scratch path per test process, file reading, running the nlrheo
// binary with its exit code and both output streams, and the check that bad input is refused.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace nlrheo::test_cli {

struct RunResult {
  int code;
  std::string out, err;
};

/// A fresh path under a folder of this process (removed first; its parent created).
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("nlrheo-cli-" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p.parent_path());
  return p;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// `nlrheo ARGS` (shell words), its exit code, stdout and stderr.
inline RunResult run(const std::string& args) {
  const std::filesystem::path o = scratch("stdout.txt"), e = scratch("stderr.txt");
  const std::string cmd = std::string(NLRHEO_BINARY) + " " + args + " >" + o.string() + " 2>" + e.string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(o), slurp(e)};
}

/// A bad input: the arguments after the command and a piece of the one line it must print.
struct BadInput {
  std::string args, needle;
};

/// `nlrheo COMMAND ARGS -o OUT FLAGS` for each case refused as bad input should be: exit 2,
/// exactly one line on stderr, containing the case's needle, and nothing written at OUT. The
/// case's command line is named in any failure.
inline void expect_refused(const std::string& command, const std::vector<BadInput>& cases,
                           const std::string& flags = "") {
  for (const BadInput& c : cases) {
    SCOPED_TRACE("nlrheo " + command + " " + c.args);
    const std::filesystem::path out = scratch("out-refused");
    const RunResult r = run(command + " " + c.args + " -o " + out.string() + flags);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << "no '" << c.needle << "' in: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << "output written for refused input";
  }
}

}  // namespace nlrheo::test_cli
