#include "nlrheo/io/plot.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include "embedded_plots.hpp"  // generated: kPlotScripts[] = {name, text}

namespace nlrheo::io {

namespace {
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

PlotResult run_plot(const std::string& name, const std::vector<std::string>& args) {
  const char* text = nullptr;
  for (const auto& s : kPlotScripts)
    if (name == s.name) text = s.text;
  if (text == nullptr) return {false, fmt::format("no plot script named '{}'", name)};

  const char* env_python = std::getenv("NLRHEO_PYTHON");
  const std::string python = env_python ? env_python : "/usr/bin/python3";
  if (::access(python.c_str(), X_OK) != 0)
    return {false, fmt::format("{} not found (install python3-matplotlib, or set NLRHEO_PYTHON)", python)};

  const auto script =
      std::filesystem::temp_directory_path() / fmt::format("nlrheo-plot-{}-{}.py", name, ::getpid());
  {
    std::ofstream out(script);
    out << text;
    if (!out) return {false, fmt::format("cannot write {}", script.string())};
  }
  std::string cmd = "MPLBACKEND=Agg " + shell_quote(python) + " " + shell_quote(script.string());
  for (const auto& a : args) cmd += " " + shell_quote(a);
  cmd += " 2>&1";
  std::string output;
  int status = -1;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) output += buf;
    status = ::pclose(p);
  }
  std::filesystem::remove(script);
  if (status != 0) {
    if (output.size() > 400) output = "..." + output.substr(output.size() - 400);
    return {false, fmt::format("plot '{}' failed: {}", name, output)};
  }
  return {true, {}};
}

}  // namespace nlrheo::io
