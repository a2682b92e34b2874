// Sweep throughput (issues 4 and 19). 1: warm-started solves per second on the shear cell at
// n = 1000 and 4000. 2: the issue-19 sweep in-process — the paper's frictional cell with local
// walls, P_b/P_w = 4, 301 values of Y_b from 0.5 to 2 — at n = 201, 1001 and 2201, in points
// per second of run_sweep with the full per-row analysis (every sweep.csv column), without the
// sinh fit (--no-fit) and without any analysis (the solves alone). Scenes are read before the
// clock starts, as `nlrheo sweep` reads them in its validation pass; the reading is timed apart.
// Each figure is the best of `repeats` runs (the machine is shared: the best is the least
// disturbed), with the median next to it.
//
// Sample run:  build/benchmarks/bench_sweep [repeats=5]        (prints tables)
//              build/benchmarks/bench_sweep 50 201           (part 2 alone at the given n: for profiling)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/sweep.hpp"

using namespace nlrheo;
using Clock = std::chrono::steady_clock;

// data/scenes/shear_cell_frictional.toml with P_w = 0.25 (P_b/P_w = 4).
static const char* kCell =
    "[scene]\ngeometry=\"shear_cell\"\n[rheology]\nlaw=\"power\"\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=8.08\n"
    "[cell]\nH=45\nDelta=5\nY_b=0.9\nP_b=1\nP_w=0.25\n[boundary.bottom]\ntype=\"local\"\n"
    "[boundary.top]\ntype=\"local\"\n[grid]\nn=2201\n[solver]\nscheme=\"compact4\"\n";

static Scene scene_at(double Y_b, int n, double P_w = 0.25) {
  ParamReader p = ParamReader::from_string(kCell, "bench");
  p.apply_override(fmt::format("cell.P_w={:.17g}", P_w));
  p.apply_override(fmt::format("grid.n={}", n));
  p.apply_override(fmt::format("cell.Y_b={:.17g}", Y_b));
  Scene s = read_scene(p);
  p.finish();
  return s;
}

static double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

static std::string load() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  return fmt::format("{:.2f} {:.2f} {:.2f}", a, b, c);
}

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  std::vector<int> sizes;
  for (int a = 2; a < argc; ++a) sizes.push_back(std::atoi(argv[a]));
  const bool sweep_only = !sizes.empty();
  if (sizes.empty()) sizes = {201, 1001, 2201};
  fmt::print("load average at start: {}\n", load());
  const auto t_first = Clock::now();
  solve_scene(scene_at(0.9, 1000, 0.4));
  fmt::print("first solve (one-time start-up included): {:.3f} s (excluded below)\n\n",
             seconds_since(t_first));

  // 1. Warm-started solves: step Y_b by +-0.001 around 0.9 and re-solve from the last solution
  //    (the issue-4 problem: strong buffers, P_w = 0.4).
  for (int n : {1000, 4000}) {
    if (sweep_only) break;
    Solver1D solver(scene_at(0.9, n, 0.4));
    Solution1D sol = solver.solve();
    std::vector<Scene> scenes;
    for (int k = 0; k < 200; ++k) scenes.push_back(scene_at(0.9 + 0.001 * (k % 2), n, 0.4));
    const int reps = 2000;
    int iterations = 0;
    const auto t0 = Clock::now();
    for (int k = 0; k < reps; ++k) {
      solver.set_scene(scenes[k % scenes.size()]);
      sol = solver.solve(sol.s);
      iterations += sol.newton.iterations;
    }
    const double dt = seconds_since(t0);
    fmt::print(
        "warm-started solves, n = {:5d}: {:8.0f} solves/s ({:.3f} ms each, {:.2f} Newton iterations each)\n",
        n, reps / dt, 1e3 * dt / reps, static_cast<double>(iterations) / reps);
  }

  // 2. The issue-19 sweep, in-process.
  std::vector<double> values;
  for (int k = 0; k < 301; ++k) values.push_back(0.5 + (2.0 - 0.5) * (static_cast<double>(k) / 300));
  fmt::print(
      "\nthe issue-19 sweep: 301 values of Y_b in [0.5, 2], P_b/P_w = 4, local walls; best (median) of {}\n",
      repeats);
  fmt::print("| n | scene reading | full analysis | without the sinh fit | solves only | fit share |\n");
  fmt::print("| --- | --- | --- | --- | --- | --- |\n");
  for (int n : sizes) {
    const auto t_read = Clock::now();
    std::vector<Scene> scenes;
    for (double v : values) scenes.push_back(scene_at(v, n));
    const double read_s = seconds_since(t_read);
    auto builder = [&](double v) {
      for (std::size_t k = 0; k < values.size(); ++k)
        if (values[k] == v) return scenes[k];
      return scene_at(v, n);  // step halving's intermediate values
    };
    std::string cells;
    double fit_share = 0;
    for (SweepAnalysis a : {SweepAnalysis::Full, SweepAnalysis::NoFit, SweepAnalysis::None}) {
      SweepOptions o;
      o.analysis = a;
      std::vector<double> t;
      int failed = 0;
      for (int r = 0; r < repeats; ++r) {
        const SweepResult res = run_sweep("cell.Y_b", values, builder, o);
        t.push_back(res.seconds);
        if (a == SweepAnalysis::Full) fit_share = res.fit_seconds / res.seconds;
        failed = 0;
        for (const auto& row : res.rows) failed += row.status == "failed";
      }
      std::sort(t.begin(), t.end());
      cells += fmt::format(" {:.0f} points/s ({:.0f}; {:.3f} s{}) |", 301 / t.front(), 301 / t[t.size() / 2],
                           t.front(), failed ? fmt::format(", {} failed", failed) : "");
    }
    fmt::print("| {} | {:.0f} scenes/s |{} {:.0f} % |\n", n, 301 / read_s, cells, 100 * fit_share);
  }
  fmt::print("load average at end: {}\n", load());
  return 0;
}
