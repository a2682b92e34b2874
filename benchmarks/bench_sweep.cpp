// Sweep throughput (issue 4): warm-started solves per second on the shear cell at n = 1000, and
// the wall time of a 301-point sweep through Y = 1 (0.5 .. 2) including scene parsing, the bulk
// fit of every row and threshold checks.
//
// Sample run:  build/benchmarks/bench_sweep            (prints a table)
#include <chrono>
#include <cstdio>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/sweep.hpp"

using namespace nlrheo;
using Clock = std::chrono::steady_clock;

static const char* kCell =
    "[rheology]\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=8.08\n[cell]\nH=45\nDelta=5\nY_b=0.9\nP_b=1\nP_w=0.4\n"
    "[grid]\nn=1000\n";

static Scene scene_at(double Y_b, int n) {
  ParamReader p = ParamReader::from_string(kCell, "bench");
  p.apply_override(fmt::format("cell.Y_b={:.17g}", Y_b));
  p.apply_override(fmt::format("grid.n={}", n));
  Scene s = read_scene(p);
  p.finish();
  return s;
}

int main() {
  // The first solve initialises PETSc: timed apart, excluded from the rates below.
  const auto t_first = Clock::now();
  solve_scene(scene_at(0.9, 1000));
  fmt::print("first solve, PETSc initialisation included: {:.3f} s (excluded below)\n\n",
             std::chrono::duration<double>(Clock::now() - t_first).count());

  // 1. Warm-started solves: step Y_b by +-0.001 around 0.9 and re-solve from the last solution.
  for (int n : {1000, 4000}) {
    Solver1D solver(scene_at(0.9, n));
    Solution1D sol = solver.solve();
    std::vector<Scene> scenes;
    for (int k = 0; k < 200; ++k) scenes.push_back(scene_at(0.9 + 0.001 * (k % 2), n));
    const int reps = 2000;
    int iterations = 0;
    const auto t0 = Clock::now();
    for (int k = 0; k < reps; ++k) {
      solver.set_scene(scenes[k % scenes.size()]);
      sol = solver.solve(sol.s);
      iterations += sol.newton.iterations;
    }
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    fmt::print(
        "warm-started solves, n = {:5d}: {:8.0f} solves/s ({:.3f} ms each, {:.2f} Newton iterations each)\n",
        n, reps / dt, 1e3 * dt / reps, static_cast<double>(iterations) / reps);
  }

  // 2. A 301-point sweep through Y = 1 with everything the CLI does per row except output.
  std::vector<double> values;
  for (int k = 0; k < 301; ++k) values.push_back(0.5 + 1.5 * k / 300);
  for (int n : {1000, 2201}) {
    const SweepResult r = run_sweep("cell.Y_b", values, [n](double v) { return scene_at(v, n); });
    int failed = 0;
    for (const auto& row : r.rows) failed += row.status == "failed";
    fmt::print("301-point sweep 0.5..2, n = {:5d}: {:.3f} s ({} solves, {} failed)\n", n, r.seconds, r.solves,
               failed);
  }
  return 0;
}
