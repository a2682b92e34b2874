// `nlrheo sweep` of a coupled flow (`geometry = "split_bottom" | "channel"`, scene/flow2d.hpp;
// docs/sweeps.md#coupled-flows): one 2D solve per value, one row each in sweep.csv with the
// summary scalars of `nlrheo solve` (split bottom: the surface shear zone r_c, W and the torques;
// channel: flux, u_surface_centre and the forces). With --jobs 1 each value starts from the
// previous value's solution (solve_flow2d's `start`); with --jobs N > 1 the values are solved
// from the built-in guess, independently, in N processes (process_pool.hpp).
#include <chrono>
#include <filesystem>
#include <iostream>
#include <limits>

#include <unistd.h>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "process_pool.hpp"
#include "sweep_common.hpp"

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
      line += "," + csv_number(x);
  } else {
    for (double x : {top("flux"), top("u_surface_centre"), at("force", "driving"), at("force", "base"),
                     at("force", "sidewalls"), at("force", "balance_error")})
      line += "," + csv_number(x);
  }
  return line + "\n";
}
}  // namespace

int run_flow2d_sweep(const SweepArgs& a, const SceneSource& src, const std::vector<double>& values) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string& param = a.params.front();
  if (a.no_fit || a.warm_fit)
    throw InputError(
        fmt::format("{}: the coupled flows' sweep has no sinh fit", a.no_fit ? "--no-fit" : "--warm-fit"));
  app::check_sweep_memory("--param", values.size(), 0);
  // Every value's scene is read (and so validated) before any work or output.
  std::vector<FlowScene> scenes;
  scenes.reserve(values.size());
  nlohmann::json resolved;
  for (std::size_t k = 0; k < values.size(); ++k) {
    try {
      ParamReader r = reader_at(src, a.sets, {{param, values[k]}});
      scenes.push_back(read_flow2d(r));
      r.finish();
      if (resolved.is_null()) resolved = r.resolved();
    } catch (const InputError& e) {
      const std::string what = e.what();
      if (values.size() == 1 || what.find("--param") != std::string::npos) throw;
      throw InputError(
          fmt::format("at {} = {} (value {} of {}): {}", param, values[k], k + 1, values.size(), what));
    }
  }
  io::check_output_folder(a.out);
  const bool polar = scenes.front().polar;
  const bool tty = ::isatty(STDERR_FILENO) && !a.quiet;
  auto progress = [&](std::size_t done, std::size_t total) {
    if (tty) std::cerr << fmt::format("\r  sweep {:4d}/{:<4d} of {}", done, total, param) << std::flush;
  };
  std::vector<std::string> lines;
  if (a.jobs == 1) {
    // Continuation: the previous converged solution starts the next value when the grid is the same.
    std::vector<double> last;
    for (std::size_t k = 0; k < values.size(); ++k) {
      const bool warm =
          !last.empty() && last.size() == scenes[k].cells() * static_cast<std::size_t>(scenes[k].dof());
      FlowSolution sol = solve_flow2d(scenes[k], true, warm ? &last : nullptr);
      sol.scene = &scenes[k];
      lines.push_back(flow_row(values[k], sol));
      if (sol.converged) last = sol.unknowns;
      progress(k + 1, values.size());
    }
  } else {
    lines = run_tasks(
        values.size(), a.jobs,
        [&](std::size_t k) {
          FlowSolution sol = solve_flow2d(scenes[k], true);
          sol.scene = &scenes[k];
          return flow_row(values[k], sol);
        },
        [&](std::size_t k) { return fmt::format("{} = {}", param, values[k]); }, progress);
  }
  if (tty) std::cerr << "\n";

  std::string csv = param + "," + (polar ? kSplitBottomColumns : kChannelColumns) + "\n";
  int failed = 0;
  for (const std::string& l : lines) {
    csv += l;
    failed += l.find(",failed,") != std::string::npos;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int flowing = static_cast<int>(values.size()) - failed;
  nlohmann::json j;
  j["param"] = param;
  j["geometry"] = to_string(scenes.front().geometry);
  j["values"] = values.size();
  j["rows"] = {{"flowing", flowing}, {"static", 0}, {"failed", failed}, {"transition", 0}};
  j["seconds"] = seconds;
  j["jobs"] = a.jobs;
  j["continuation"] = a.jobs == 1;
  j["scene_first_value"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  const std::filesystem::path out(a.out);
  if (output_rank()) {
    io::ensure_directory(out);
    io::write_file_atomic(out / "sweep.csv", csv);
    io::write_file_atomic(out / "sweep.json", io::to_json_text(j));
    if (!a.no_plot) {
      const auto p = io::run_plot("sweep", {(out / "sweep.csv").string(), (out / "sweep.json").string(),
                                            (out / "sweep.png").string()});
      if (!p.ok) warn(p.message);
    }
    if (!a.quiet)
      std::cout << fmt::format(
          "{} values of {} ({}) in {:.3f} s ({} jobs{}): {} flowing, {} failed\n  wrote {}\n", values.size(),
          param, to_string(scenes.front().geometry), seconds, a.jobs,
          a.jobs == 1 ? ", each value from the last" : "", flowing, failed, out.string());
  }
  if (failed > 0)
    throw SolverError(
        fmt::format("{} of {} values failed (see {})", failed, values.size(), (out / "sweep.csv").string()));
  return kExitOk;
}

}  // namespace nlrheo::cli
