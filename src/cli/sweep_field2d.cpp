// `nlrheo sweep` of a field2d scene (docs/sweeps.md#field2d): one 2D solve per value of a key of
// the scene (rheology.nu, rheology.mu_c, a boundary's I, ...), one row each in sweep.csv with the
// solve's diagnostics and the ranges of I. With --jobs 1 each value starts Newton from the
// secant through the last two values' ln I (solve_scene2d's `start`), skipping the grid
// sequence; the fine grid's PETSc objects are kept from value to value. The driver is
// sweep_2d.cpp.
#include <algorithm>
#include <cmath>
#include <iterator>

#include <fmt/format.h>

#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/scene2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "sweep_2d.hpp"

namespace nlrheo::cli {

namespace {
constexpr const char* kColumns =
    "status,method,newton_iterations,krylov_iterations,residual_norm,I_min,I_max,I_mean,fraction_above_yield,"
    "u_min,u_max,seconds";

std::string field_row(double value, const Scene2D& scene, const Solution2D& sol) {
  std::string line =
      fmt::format("{},{},{},{},{},{}", csv_number(value), to_string(sol.status), sol.method,
                  sol.newton.iterations, sol.newton.linear_iterations, csv_number(sol.newton.residual_norm));
  double lo = NAN, hi = NAN, mean = NAN;
  if (sol.status != Status2D::Failed && !sol.I.empty()) {
    const auto [a, b] = std::minmax_element(sol.I.begin(), sol.I.end());
    lo = *a, hi = *b, mean = 0;
    for (double I : sol.I) mean += I;
    mean /= static_cast<double>(sol.I.size());
  }
  std::size_t above = 0;
  for (double y : scene.field.Y) above += y > 1;
  const double fraction = static_cast<double>(above) / static_cast<double>(scene.field.size());
  double u_lo = NAN, u_hi = NAN;  // the anti-plane velocity's range, blank without one
  if (!sol.u.empty()) {
    const auto [a, b] = std::minmax_element(sol.u.begin(), sol.u.end());
    u_lo = *a, u_hi = *b;
  }
  for (double x : {lo, hi, mean, fraction, u_lo, u_hi, sol.seconds})
    fmt::format_to(std::back_inserter(line), ",{}", csv_number(x));
  return line + "\n";
}
}  // namespace

int run_field2d_sweep(const SweepArgs& a, const SceneSource& src, const std::vector<double>& values) {
  Sweep2DModel model;
  const std::vector<Scene2D> scenes = read_2d_values(
      a, src, values,
      [](ParamReader& r) {
        (void)r.get_string("scene.geometry");  // "field2d", which brought the sweep here
        return read_scene2d(r);
      },
      model);
  // Every value's scene (its stress field, some 8 numbers a node) is held from the reading on.
  app::check_sweep_memory("--param", values.size(),
                          values.size() * 8 * sizeof(double) * scenes.front().field.size());
  io::check_output_folder(a.out);
  model.geometry = "field2d";
  model.columns = kColumns;
  model.secant_predictor = true;
  // One Newton's PETSc objects for the whole sweep, rebuilt only when a value changes the grid or
  // the solver options (Solver2DContext in solve2d.hpp); the rows are those without it. With
  // --jobs > 1 every value is a child process of its own, which ends by std::exit without this
  // frame's destructors: a context there would keep nothing for a second value and its objects
  // would outlive PETSc (LeakSanitizer reports them), so those solves take none.
  Solver2DContext context;
  Solver2DContext* const kept = a.jobs == 1 ? &context : nullptr;
  model.solve = [&, kept](std::size_t k, const std::vector<double>* start) {
    Solution2D sol = solve_scene2d(scenes[k], true, start, kept);
    Sweep2DRow row{field_row(values[k], scenes[k], sol), {}};
    if (sol.status == Status2D::Flowing) row.state = std::move(sol.s);
    return row;
  };
  return run_2d_sweep(a, values, model);
}

}  // namespace nlrheo::cli
