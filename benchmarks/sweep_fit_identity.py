#!/usr/bin/python3
"""Checks that the sinh fit (src/calibration/profile_fit.cpp, least_squares.cpp) gives the same
bits as at an older revision: the sweep's analysis is made cheaper only by exact savings
(issue 19), and the stored sweeps (tests/solver/test_sweep_reference.cpp) cover one geometry.

One driver, compiled twice: with the two files (and their headers) as they were at REV, and as
they are in the work tree, both linked to the work tree's built libraries for the rest. It fits
1200 profiles: the sweep's d/4 heights (mirror-symmetric), perturbed (asymmetric) heights,
weighted data, a coarse grid with a point beyond H/2, ell from H/40 to 3.5 H (degenerate and
non-converged fits included), each without a workspace, with one, and warm-started, and prints
every SinhFit field to 17 digits with the message. Exit 0 if the two outputs are identical.

Usage: benchmarks/sweep_fit_identity.py [REV=main] [--build build]
"""
import argparse
import os
import subprocess
import sys
import tempfile

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
FILES = ["include/nlrheo/calibration/profile_fit.hpp", "include/nlrheo/calibration/least_squares.hpp",
         "src/calibration/profile_fit.cpp", "src/calibration/least_squares.cpp", "src/calibration/validate.hpp"]

DRIVER = r'''
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
#include "nlrheo/calibration/profile_fit.hpp"
namespace nc = nlrheo::calibration;
static void print(const nc::SinhFit& f) {
  std::printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d %d %d %d %s\n",
              f.gamma_dot_inf, f.gamma_dot_inf_err, f.ell, f.ell_err, f.covariance, f.correlation, f.u_edge,
              f.u_center, f.rms_residual, f.chi2, f.dof_effective, f.sigma_estimate, f.condition_number,
              f.edge_nonlinearity, f.converged, f.degenerate, f.correlated, f.iterations, f.message.c_str());
}
int main() {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> N(0, 1);
  nc::SinhFitWorkspace ws, warm(true);
  for (int c = 0; c < 400; ++c) {
    const double H = (c % 3 == 0) ? 45.0 : 20.0 + 0.37 * (c % 50);
    const double ell = (c % 40 < 33) ? 0.5 + 0.2 * (c % 40) : H * 0.5 * (c % 40 - 32), gd = 0.01 + 0.001 * (c % 7);
    const int kind = c % 4;  // 0: d/4 heights, 1: perturbed heights, 2: weighted, 3: coarse, one point beyond H/2
    const int m = kind == 3 ? 30 : static_cast<int>(std::floor(H / 0.25 + 1e-9));
    std::vector<double> z, u, e, none;
    for (int k = 0; k <= m; ++k)
      z.push_back(k == m ? H / 2 : kind == 1 ? -H / 2 + H * k / m * (1 + 0.01 * std::sin(k)) : -H / 2 + k * H / m);
    if (kind == 3) z.push_back(H / 2 + 0.5 * H / m);
    const double noise = (c % 5) * 1e-4;
    for (double zz : z) {
      u.push_back(nc::sinh_profile(std::clamp(zz, -H / 2, H / 2), gd, ell, 0.01, 0.3, H) + noise * N(rng));
      e.push_back(1e-4 + 1e-4 * std::abs(N(rng)));
    }
    const std::vector<double>& err = kind == 2 ? e : none;
    for (nc::SinhFitWorkspace* w : {static_cast<nc::SinhFitWorkspace*>(nullptr), &ws, &warm}) {
      try {
        print(nc::fit_sinh_profile(z, u, err, H, w));
      } catch (const std::exception& x) {
        std::printf("InputError %s\n", x.what());
      }
    }
  }
}
'''


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("rev", nargs="?", default="main")
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    a = ap.parse_args()
    libs = [os.path.join(a.build, "src", "libnlrheo_calibration.a"), os.path.join(a.build, "src", "libnlrheo_core.a")]
    for lib in libs:
        if not os.path.exists(lib):
            sys.exit(f"{lib} not found: build the nlrheo target first")
    flags = ["-O3", "-DNDEBUG", "-std=c++20", "-DFMT_SHARED", "-isystem", "/usr/include/eigen3"]
    with tempfile.TemporaryDirectory() as tmp:
        old = os.path.join(tmp, "old")
        for f in FILES:
            os.makedirs(os.path.join(old, os.path.dirname(f)), exist_ok=True)
            text = subprocess.run(["git", "-C", ROOT, "show", f"{a.rev}:{f}"], check=True, capture_output=True).stdout
            with open(os.path.join(old, f), "wb") as out:
                out.write(text)
        driver = os.path.join(tmp, "driver.cpp")
        with open(driver, "w") as out:
            out.write(DRIVER)
        outputs = []
        for name, tree in (("old", old), ("new", ROOT)):
            exe = os.path.join(tmp, f"driver_{name}")
            srcs = [os.path.join(tree, "src/calibration/profile_fit.cpp"), os.path.join(tree, "src/calibration/least_squares.cpp")]
            # The revision's headers first; the rest (core/error.hpp, the rheology) from the work tree.
            cmd = ["g++", *flags, "-I", os.path.join(tree, "include"), "-I", os.path.join(ROOT, "include"), "-o", exe,
                   driver, *srcs, *libs, "-lfmt", "-ltomlplusplus"]
            subprocess.run(cmd, check=True)
            outputs.append(subprocess.run([exe], check=True, capture_output=True, text=True).stdout)
    lines = [o.splitlines() for o in outputs]
    diff = [i for i, (x, y) in enumerate(zip(*lines)) if x != y]
    print(f"{len(lines[1])} fits, {len(diff)} differ from {a.rev} (len {len(lines[0])} / {len(lines[1])})")
    for i in diff[:5]:
        print(f"  fit {i}:\n    {a.rev}: {lines[0][i][:160]}\n    now: {lines[1][i][:160]}")
    return 0 if not diff and len(lines[0]) == len(lines[1]) else 1


if __name__ == "__main__":
    sys.exit(main())
