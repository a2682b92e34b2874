// `nlrheo sweep` of a coupled flow (`geometry = "split_bottom" | "channel"`, scene/flow2d.hpp;
// docs/sweeps.md#coupled-flows): one 2D solve per value, one row each in sweep.csv with the
// summary scalars of `nlrheo solve` (split bottom: the surface shear zone r_c, W and the torques;
// channel: flux, u_surface_centre and the forces). The driver (sweep_2d.cpp) starts each value
// from the previous value's solution (solve_flow2d's `start`) with --jobs 1, or solves the values
// from the built-in guess, independently, in N processes.
#include <iterator>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "sweep_2d.hpp"

namespace nlrheo::cli {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kSplitBottomColumns =
    "status,method,newton_iterations,pseudo_time_steps,residual_norm,r_c,r_c_error,W,W_error,torque_driven,"
    "torque_resisting,balance_error";
constexpr const char* kChannelColumns =
    "status,method,newton_iterations,pseudo_time_steps,residual_norm,flux,u_surface_centre,force_driving,"
    "force_base,force_sidewalls,balance_error";

double number(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kNaN; }

// One line of sweep.csv from the solution's summary (the numbers summary.json would hold).
std::string flow_row(double value, const FlowSolution& sol) {
  const nlohmann::json j = flow2d_summary(sol, nlohmann::json::object());
  std::string method = sol.method;
  for (char& c : method)
    if (c == ',' || c == '\n') c = ';';  // a CSV field
  std::string line =
      fmt::format("{},{},{},{},{},{}", csv_number(value), sol.converged ? "flowing" : "failed", method,
                  sol.newton_iterations, sol.pseudo_time_steps, csv_number(sol.residual_norm));
  auto at = [&](const char* a, const char* b) {
    return j.contains(a) && j[a].contains(b) ? number(j[a][b]) : kNaN;
  };
  auto top = [&](const char* a) { return j.contains(a) ? number(j[a]) : kNaN; };
  if (sol.scene->polar) {
    for (double x : {at("shear_zone", "r_c"), at("shear_zone", "r_c_error"), at("shear_zone", "W"),
                     at("shear_zone", "W_error"), at("torque", "driven"), at("torque", "resisting"),
                     at("torque", "balance_error")})
      fmt::format_to(std::back_inserter(line), ",{}", csv_number(x));
  } else {
    for (double x : {top("flux"), top("u_surface_centre"), at("force", "driving"), at("force", "base"),
                     at("force", "sidewalls"), at("force", "balance_error")})
      fmt::format_to(std::back_inserter(line), ",{}", csv_number(x));
  }
  return line + "\n";
}
}  // namespace

int run_flow2d_sweep(const SweepArgs& a, const SceneSource& src, const std::vector<double>& values) {
  Sweep2DModel model;
  const std::vector<FlowScene> scenes = read_2d_values(
      a, src, values, [](ParamReader& r) { return read_flow2d(r); }, model);
  app::check_sweep_memory("--param", values.size(), 0);
  io::check_output_folder(a.out);
  model.geometry = to_string(scenes.front().geometry);
  model.columns = scenes.front().polar ? kSplitBottomColumns : kChannelColumns;
  model.solve = [&](std::size_t k, const std::vector<double>* start) {
    const FlowScene& scene = scenes[k];
    // A start from a grid of another size is no start.
    if (start != nullptr && start->size() != scene.cells() * static_cast<std::size_t>(scene.dof()))
      start = nullptr;
    FlowSolution sol = solve_flow2d(scene, true, start);
    sol.scene = &scene;
    Sweep2DRow row{flow_row(values[k], sol), {}};
    if (sol.converged) row.state = std::move(sol.unknowns);
    return row;
  };
  return run_2d_sweep(a, values, model);
}

}  // namespace nlrheo::cli
