// The cost of an NGF solve against a gradient-model solve at equal accuracy (issue 17): the
// paper's shear cell, frictional gradient law (data/scenes/shear_cell_frictional.toml) and NGF
// glass beads (data/scenes/ngf_glass_beads.toml), on the same grids with the same scheme. The
// accuracy of each is its own discretisation error: max |u - u_ref| / U_w on the grid nodes,
// u_ref the same model's compact6 solution at 8x the points (interpolated onto the coarse nodes
// exactly: every coarse node is a fine node). Time: the median of `repeats` cold solves
// (scene read once; solve_scene, i.e. the stress field, the solve and the velocity).
//
// Sample run:  build/benchmarks/bench_ngf_cost data/scenes 15
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/solve1d.hpp"

using namespace nlrheo;
using Clock = std::chrono::steady_clock;

namespace {

Scene scene_at(const std::string& file, int n, const char* scheme) {
  ParamReader p = ParamReader::from_file(file);
  p.apply_override(fmt::format("grid.n={}", n));
  p.apply_override(fmt::format("solver.scheme=\"{}\"", scheme));
  Scene s = read_scene(p);
  p.finish();
  return s;
}

double median_seconds(const Scene& s, int repeats) {
  std::vector<double> t;
  for (int k = 0; k < repeats; ++k) {
    const auto t0 = Clock::now();
    const Solution1D sol = solve_scene(s);
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    if (sol.status != FlowStatus::Flowing) std::exit(3);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_ngf_cost SCENE_DIR REPEATS\n");
    return 2;
  }
  const std::string dir = argv[1];
  const int repeats = std::max(1, std::atoi(argv[2]));
  const struct {
    const char* name;
    std::string file;
  } models[] = {{"gradient", dir + "/shear_cell_frictional.toml"}, {"ngf", dir + "/ngf_glass_beads.toml"}};
  (void)solve_scene(scene_at(models[0].file, 551, "compact4"));  // PETSc initialisation: not timed
  fmt::print("{:>9} {:>13} {:>6} {:>12} {:>12} {:>10}\n", "model", "scheme", "n", "median_ms", "err_u/U_w",
             "iterations");
  for (const char* scheme : {"second_order", "compact4"})
    for (int n : {551, 2201, 8801})
      for (const auto& m : models) {
        const Scene s = scene_at(m.file, n, scheme);
        const Solution1D sol = solve_scene(s);
        const Solution1D ref = solve_scene(scene_at(m.file, 8 * (n - 1) + 1, "compact6"));
        double err = 0;
        for (std::size_t i = 0; i < sol.u.size(); ++i)
          err = std::max(err, std::fabs(sol.u[i] - ref.u[8 * i]));
        fmt::print("{:>9} {:>13} {:>6} {:>12.4f} {:>12.3e} {:>10}\n", m.name, scheme, n,
                   1e3 * median_seconds(s, repeats), err / sol.wall_velocity, sol.newton.iterations);
      }
  return 0;
}
