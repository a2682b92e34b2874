#pragma once
// Shared by the cli tests: a scratch path per test process, file reading, and running the
// nlrheo binary with its exit code and both output streams.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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

}  // namespace nlrheo::test_cli
