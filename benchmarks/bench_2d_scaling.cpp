// 2D solver scaling (issue 5): wall time, Newton and Krylov iterations and peak memory of one
// cold solve of a field2d scene on an N x N grid. One solve per process, so the peak RSS is that
// solve's. Prints one CSV row (rank 0):
//   n_x,n_z,unknowns,ranks,preconditioner,seconds,newton,krylov,peak_rss_mib,us_per_unknown,residual
//
// Sample runs:
//   bench_2d_scaling --n 256                       # default scene and preconditioner (auto)
//   bench_2d_scaling --n 512 --pc mg --scene data/scenes/field2d_shear_band.toml
//   mpirun -n 2 bench_2d_scaling --n 1024          # (as root: OMPI_ALLOW_RUN_AS_ROOT=1 ...)
//   benchmarks/run_2d_scaling.sh                   # the whole table and plot of RESULTS.md
//   bench_2d_scaling --scene S.toml --out DIR      # app::solve2d_into (what `nlrheo solve` does) on S as written
//   bench_2d_scaling --n 512 --warm rheology.nu=0.1  # also the warm solves of a sweep (columns warm_*)
//   bench_2d_scaling --flow data/scenes/split_bottom.toml --set grid.n_r=256 --set grid.n_z=128
//       # a coupled flow (issue 27) on its own grid: unknowns = cells x fields; the yardstick on a
//       # node grid of (cells + 1) per direction, i.e. as many intervals as cells
//
// --warm KEY=STEP: after the cold solve at the scene's KEY = v, the scenes at v + STEP and
// v + 2 STEP are solved as `nlrheo sweep` does (docs/sweeps.md#field2d): the first from the cold
// solution, the second from the secant through both. The warm_* columns are the second's, a
// sweep's steady state; blank without --warm. As in a sweep, the three solves share one
// Solver2DContext (the fine grid's PETSc objects are built once); --no-reuse builds them for
// every solve (the behaviour before the context, issue 29).
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/app/outputs.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "nlrheo/solvers/newton2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "support/poisson_yardstick.hpp"
#include "support/timing.hpp"

namespace {
// Multigrid levels of the yardstick on n nodes (n - 1 intervals): halvings while even and >= 8 after.
int node_levels(int n) {
  int levels = 1;
  for (int m = n - 1; m % 2 == 0 && m / 2 >= 8; m /= 2) ++levels;
  return levels;
}

// --flow: one cold coupled solve (solve_flow2d) and the yardstick on as many intervals as cells.
int flow_row(const std::string& path, const std::vector<std::string>& overrides, bool header) {
  nlrheo::ParamReader r = nlrheo::ParamReader::from_file(path);
  for (const auto& o : overrides) r.apply_override(o);
  const nlrheo::FlowScene scene = nlrheo::read_flow2d(r);
  r.finish();
  const double cpu0 = nlrheo::bench::cpu_seconds();
  const nlrheo::FlowSolution sol = nlrheo::solve_flow2d(scene);
  const double cpu = nlrheo::bench::cpu_seconds() - cpu0;
  for (const auto& l : sol.levels)
    std::fprintf(stderr, "  level %d x %d: %d Newton, %d pseudo-time, %.4f s\n", l.n_x, l.n_z,
                 l.newton_iterations, l.pseudo_time_steps, l.seconds);
  const int nx = scene.n_x + 1, nz = scene.n_z + 1;
  const nlrheo::bench::PoissonCost poisson = nlrheo::bench::poisson_yardstick(
      nx, nz, false, false, 1.0, 1.0, std::min(node_levels(nx), node_levels(nz)));
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
  if (rank != nullptr && std::strcmp(rank, "0") != 0) return sol.converged ? 0 : 3;
  const double cells = static_cast<double>(scene.cells()), unknowns = cells * scene.dof();
  if (header)
    std::printf(
        "geometry,model,n_x,n_z,cells,fields,unknowns,ranks,seconds,newton,cpu_seconds,cpu_us_per_unknown,"
        "peak_rss_mib,poisson_cpu_seconds,poisson_solves,poisson_solves_per_field,status\n");
  std::printf("%s,%s,%d,%d,%.0f,%d,%.0f,%d,%.4f,%d,%.4f,%.4f,%.1f,%.4f,%.2f,%.2f,%s\n",
              nlrheo::to_string(scene.geometry), scene.rheology.is_ngf() ? "ngf" : "gradient", scene.n_x,
              scene.n_z, cells, scene.dof(), unknowns, sol.ranks, sol.seconds, sol.newton_iterations, cpu,
              1e6 * cpu / unknowns, ru.ru_maxrss / 1024.0, poisson.cpu_seconds, cpu / poisson.cpu_seconds,
              cpu / poisson.cpu_seconds / scene.dof(), sol.converged ? "converged" : "failed");
  return sol.converged ? 0 : 3;
}
}  // namespace

int main(int argc, char** argv) {
  std::string scene_path =
      (std::filesystem::path(NLRHEO_SOURCE_DIR) / "data/scenes/field2d_modulated_cell.toml").string();
  std::string pc = "auto";
  int n = 128;
  bool header = false;
  std::vector<std::string>
      overrides;      // --set KEY=VALUE, applied after the grid (e.g. solver.grid_sequence=false)
  std::string warm;   // --warm KEY=STEP
  bool reuse = true;  // --no-reuse: no Solver2DContext across the --warm solves
  std::string flow;   // --flow SCENE: a split_bottom or channel scene instead of field2d
  std::string
      out_dir;  // --out DIR: the whole `nlrheo solve` path (app::solve2d_into) at the scene's own grid
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--n" && i + 1 < argc) n = std::atoi(argv[++i]);
    else if (a == "--pc" && i + 1 < argc) pc = argv[++i];
    else if (a == "--scene" && i + 1 < argc) scene_path = argv[++i];
    else if (a == "--header") header = true;
    else if (a == "--out" && i + 1 < argc) out_dir = argv[++i];
    else if (a == "--set" && i + 1 < argc) overrides.push_back(argv[++i]);
    else if (a == "--warm" && i + 1 < argc) warm = argv[++i];
    else if (a == "--no-reuse") reuse = false;
    else if (a == "--flow" && i + 1 < argc) flow = argv[++i];
    else {
      std::cerr
          << "usage: bench_2d_scaling [--n N] [--pc auto|mg|hypre|gamg|ilu|lu] [--scene FILE] "
             "[--header] [--out DIR] [--set KEY=VALUE]... [--warm KEY=STEP [--no-reuse]] [--flow SCENE]\n";
      return 2;
    }
  }
  try {
    if (!out_dir.empty()) {
      nlrheo::ParamReader r = nlrheo::ParamReader::from_file(scene_path);
      (void)r.get_string("scene.geometry");
      std::vector<std::string> warnings;
      const auto solved = nlrheo::app::solve2d_into(r, out_dir, true, warnings);
      for (const auto& w : warnings) std::cerr << "warning: " << w << "\n";
      std::cout << nlrheo::to_string(solved.solution.status) << ": " << solved.solution.message << "\n";
      return 0;
    }
    // Warm-up: PETSc/MPI start-up (0.1-0.2 s) is not part of the solve being measured.
    {
      nlrheo::ParamReader w = nlrheo::ParamReader::from_file(scene_path);
      w.apply_override("grid.n_x=8");
      w.apply_override("grid.n_z=9");
      if (w.has("field2d.velocity")) w.apply_override("field2d.velocity=\"none\"");
      (void)w.get_string("scene.geometry");
      const nlrheo::Scene2D s = nlrheo::read_scene2d(w);
      (void)nlrheo::solve_scene2d(s);
    }
    if (!flow.empty()) return flow_row(flow, overrides, header);
    // The scene on the benchmark's grid, with KEY = value when `key` is given.
    auto read_at = [&](const std::string& key, double value) {
      nlrheo::ParamReader r = nlrheo::ParamReader::from_file(scene_path);
      // A non-periodic direction gets N + 1 nodes (N intervals), so that geometric multigrid can
      // coarsen it; a periodic one N nodes (N intervals too).
      const bool periodic_x = r.has("boundary.left.type") && r.get_string("boundary.left.type") == "periodic";
      const bool periodic_z =
          r.has("boundary.bottom.type") && r.get_string("boundary.bottom.type") == "periodic";
      r.apply_override(fmt::format("grid.n_x={}", periodic_x ? n : n + 1));
      r.apply_override(fmt::format("grid.n_z={}", periodic_z ? n : n + 1));
      r.apply_override(fmt::format("solver.preconditioner=\"{}\"", pc));
      for (const auto& o : overrides) r.apply_override(o);
      if (!key.empty()) r.apply_override(fmt::format("{}={:.17g}", key, value));
      if (r.has("field2d.velocity"))
        r.apply_override(
            "field2d.velocity=\"none\"");  // the solve only: velocity is a separate Poisson solve
      (void)r.get_string("scene.geometry");
      nlrheo::Scene2D sc = nlrheo::read_scene2d(r);
      if (r.has("field2d.direction")) (void)r.get_string("field2d.direction");  // unused without velocity
      r.finish();
      return sc;
    };
    const nlrheo::Scene2D scene = read_at("", 0);
    // CPU seconds beside the wall time: on a shared machine the wall time measures the load too.
    // Made before the clock starts, freed before the yardstick runs (the peak RSS stays the solve's).
    auto context = !warm.empty() && reuse ? std::make_unique<nlrheo::Solver2DContext>() : nullptr;
    const double cpu0 = nlrheo::bench::cpu_seconds();
    const nlrheo::Solution2D sol = nlrheo::solve_scene2d(scene, true, nullptr, context.get());
    const double cpu = nlrheo::bench::cpu_seconds() - cpu0;
    for (const auto& l : sol.levels)  // the grid sequence's coarse levels, to stderr
      std::fprintf(stderr, "  level %d x %d: %d Newton, %d Krylov, %.4f s\n", l.n_x, l.n_z,
                   l.newton_iterations, l.krylov_iterations, l.seconds);
    // --warm: two more values, as a sweep solves them (docs/sweeps.md#field2d).
    nlrheo::Solution2D warm_sol;
    double warm_cpu = 0;
    if (!warm.empty() && sol.status == nlrheo::Status2D::Flowing) {
      const std::size_t eq = warm.find('=');
      if (eq == std::string::npos) throw std::runtime_error("--warm " + warm + ": want KEY=STEP");
      const std::string key = warm.substr(0, eq);
      const double step = std::stod(warm.substr(eq + 1));
      nlrheo::ParamReader base = nlrheo::ParamReader::from_file(scene_path);
      for (const auto& o : overrides) base.apply_override(o);
      const double v0 = base.get_double(key);
      const nlrheo::Scene2D s1 = read_at(key, v0 + step), s2 = read_at(key, v0 + 2 * step);
      const nlrheo::Solution2D sol1 = nlrheo::solve_scene2d(s1, true, &sol.s, context.get());
      const std::vector<double> start = nlrheo::secant_start(sol.s, v0, sol1.s, v0 + step, v0 + 2 * step);
      const double w0 = nlrheo::bench::cpu_seconds();
      warm_sol = nlrheo::solve_scene2d(s2, true, &start, context.get());
      warm_cpu = nlrheo::bench::cpu_seconds() - w0;
      std::fprintf(stderr, "  warm %s = %g: %s, %d Newton; %s = %g: %s, %d Newton\n", key.c_str(), v0 + step,
                   sol1.method.c_str(), sol1.newton.iterations, key.c_str(), v0 + 2 * step,
                   warm_sol.method.c_str(), warm_sol.newton.iterations);
      if (context)
        std::fprintf(stderr, "  solver objects built %d, reused %d times\n", context->built, context->reused);
    }
    context.reset();
    const nlrheo::StressField2D& f = scene.field;
    const nlrheo::bench::PoissonCost poisson = nlrheo::bench::poisson_yardstick(
        f.n_x, f.n_z, f.periodic_x, f.periodic_z, f.h_x, f.h_z, nlrheo::multigrid_levels(f));
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
    if (rank == nullptr || std::strcmp(rank, "0") == 0) {
      const double unknowns = static_cast<double>(scene.field.size());
      if (header)
        std::printf(
            "n_x,n_z,unknowns,ranks,preconditioner,seconds,newton,krylov,peak_rss_mib,us_per_unknown,"
            "residual,status,cpu_seconds,cpu_us_per_unknown,poisson_cpu_seconds,poisson_iterations,"
            "poisson_solves,warm_newton,warm_cpu_us_per_unknown,warm_poisson_solves,poisson_seconds\n");
      std::printf("%d,%d,%.0f,%d,%s,%.4f,%d,%d,%.1f,%.4f,%.3e,%s,%.4f,%.4f,%.4f,%d,%.2f", scene.field.n_x,
                  scene.field.n_z, unknowns, sol.ranks, pc.c_str(), sol.seconds, sol.newton.iterations,
                  sol.newton.linear_iterations, ru.ru_maxrss / 1024.0, 1e6 * sol.seconds / unknowns,
                  sol.newton.residual_norm, nlrheo::to_string(sol.status), cpu, 1e6 * cpu / unknowns,
                  poisson.cpu_seconds, poisson.iterations, cpu / poisson.cpu_seconds);
      if (warm_cpu > 0)
        std::printf(",%d,%.4f,%.2f", warm_sol.newton.iterations, 1e6 * warm_cpu / unknowns,
                    warm_cpu / poisson.cpu_seconds);
      else std::printf(",,,");
      std::printf(",%.4f\n", poisson.seconds);
    }
    return sol.status == nlrheo::Status2D::Failed ? 3 : 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_2d_scaling: " << e.what() << "\n";
    return 3;
  }
}
