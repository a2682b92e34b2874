// The cost of one `solve` called in a loop from C++: what nlrheo.solve does per call from Python
// (benchmarks/bench_python_solve.py runs the same loop there), so the two numbers compare the
// binding's overhead and nothing else. Per call: the scene file re-read with one override,
// validated, solved cold, the bulk analysed and the summary built.
//
// Sample run:  build/benchmarks/bench_solve_loop data/scenes/shear_cell_frictional.toml 200
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"

using namespace nlrheo;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_solve_loop SCENE CALLS\n");
    return 2;
  }
  const int calls = std::atoi(argv[2]);
  auto one = [&](int k) {
    ParamReader p = ParamReader::from_file(argv[1]);
    p.apply_override(fmt::format("cell.Y_b={:.17g}", 0.8 + 1e-4 * k));
    const Scene scene = read_scene(p);
    p.finish();
    const Solution1D sol = solve_scene(scene);
    return summary_json(scene, p.resolved(), sol, analyse_bulk(scene, sol)).size();
  };
  one(0);  // the first call initialises PETSc: not timed (the Python loop skips it too)
  std::size_t sink = 0;
  const auto t0 = Clock::now();
  for (int k = 1; k <= calls; ++k) sink += one(k);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  fmt::print("C++ API: {} calls in {:.3f} s, {:.3f} ms per call (checksum {})\n", calls, s, 1e3 * s / calls,
             sink);
  return 0;
}
