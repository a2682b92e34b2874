// The profiles plot of `nlrheo dem`, embedded as text and run with Debian's python3.
//
// Why not src/io/plots/ with io::run_plot: with two or more scripts there the embedding step
// of the build currently fails (the script list is split by the shell), so this script is kept
// here until that is fixed; it then moves to src/io/plots/dem_profiles.py unchanged.
#include "plot.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <unistd.h>

namespace nlrheo::dem::detail {

namespace {
constexpr const char* kScript = R"nlrheo_py("""Profiles of a DEM run: u_x, phi, sigma_zz and Y across the cell (with standard errors).

Usage: dem_profiles.py profiles.csv profiles.png
"""
import csv
import sys

import matplotlib.pyplot as plt


def read(path):
    rows = [r for r in open(path) if not r.startswith("#")]
    reader = csv.DictReader(rows)
    cols = {}
    for r in reader:
        for k, v in r.items():
            cols.setdefault(k, []).append(float(v))
    return cols


def main():
    c = read(sys.argv[1])
    z = c["z"]
    fig, axes = plt.subplots(1, 4, figsize=(13, 4.5), sharey=True)
    panels = [("u_x", r"$u_x$ [$\sqrt{P/\rho}$]"), ("phi", r"$\phi$"),
              ("sigma_zz", r"$\sigma_{zz}$ [P]"), ("Y", r"$Y = |\sigma_{xz}|/(\mu_c \sigma_{zz})$")]
    for ax, (name, label) in zip(axes, panels):
        ax.errorbar(c[name], z, xerr=c[name + "_err"], fmt=".-", ms=2, lw=0.7, elinewidth=0.5)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("z [d]")
    fig.suptitle("nlrheo dem: time-averaged profiles")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=120)


if __name__ == "__main__":
    main()
)nlrheo_py";

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

std::string plot_profiles(const std::filesystem::path& csv, const std::filesystem::path& png) {
  const char* env = std::getenv("NLRHEO_PYTHON");
  const std::string python = env ? env : "/usr/bin/python3";
  if (::access(python.c_str(), X_OK) != 0)
    return fmt::format("{} not found (install python3-matplotlib, or set NLRHEO_PYTHON)", python);
  const auto script = std::filesystem::temp_directory_path() /
                      fmt::format("nlrheo-dem-plot-{}.py", ::getpid());
  {
    std::ofstream f(script);
    f << kScript;
    if (!f) return fmt::format("cannot write {}", script.string());
  }
  const std::string cmd = "MPLBACKEND=Agg " + quote(python) + " " + quote(script.string()) + " " +
                          quote(csv.string()) + " " + quote(png.string()) + " 2>&1";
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
    return "profiles plot failed: " + output;
  }
  return {};
}

}  // namespace nlrheo::dem::detail
