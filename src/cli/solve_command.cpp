// `nlrheo solve SCENE -o OUT`: one steady profile of the non-local law (1D geometries here,
// `geometry = "field2d"` handed to the 2D solver).
//
// Order of work, so that nothing is half-written: read and validate the whole scene (exit 2
// on any problem, before the output folder is touched), solve, then write each file
// atomically. A numerical failure writes summary.json with status "failed" and diagnostics,
// removes any stale profile from an earlier run, and exits 3.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>

#include "commands.hpp"
#include "nlrheo/app/outputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/default_scenes.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"

namespace nlrheo::cli {

namespace {
struct SolveArgs {
  std::string scene;
  std::string out = "out";
  std::vector<std::string> sets;
  bool no_plot = false;
  bool quiet = false;
};

// `geometry = "field2d"`: the 2D scene reader, the (collective) solve, the outputs on rank 0.
int run_solve2d(ParamReader& reader, const SolveArgs& a) {
  std::vector<std::string> warnings;
  io::check_output_folder(a.out);  // before the solve: -o naming a file is bad input
  const auto [scene, sol] = app::solve2d_into(reader, a.out, !a.no_plot, warnings);
  if (!output_rank()) return kExitOk;
  for (const auto& w : warnings) warn(w);
  if (!a.quiet) {
    std::cout << fmt::format("{}: {} ({})\n", reader.source_name(), to_string(sol.status), sol.message);
    std::cout << fmt::format("  {} x {} nodes on {} rank(s), {:.3g} s\n", scene.field.n_x, scene.field.n_z,
                             sol.ranks, sol.seconds);
    if (!sol.u.empty())
      std::cout << fmt::format("  anti-plane velocity: u_y in [{:.6g}, {:.6g}], gradient mismatch {:.2e}\n",
                               *std::min_element(sol.u.begin(), sol.u.end()),
                               *std::max_element(sol.u.begin(), sol.u.end()), sol.velocity_mismatch);
    std::cout << fmt::format("  wrote {}\n", std::filesystem::path(a.out).string());
  }
  return kExitOk;
}

// `geometry = "split_bottom" | "channel"`: momentum balance with the non-local law (flow2d.hpp).
int run_solve_flow(ParamReader& reader, const SolveArgs& a) {
  std::vector<std::string> warnings;
  const app::SolvedFlow solved =
      app::solve_flow2d_into(reader, a.out, !a.no_plot, warnings, !a.quiet && ::isatty(STDERR_FILENO) == 1);
  const FlowScene& scene = solved.scene;
  const FlowSolution& sol = solved.solution;
  if (!output_rank()) return kExitOk;
  for (const auto& w : warnings) warn(w);
  if (!a.quiet) {
    std::cout << fmt::format("{}: {} ({}), {} x {} cells on {} rank(s), {:.3g} s\n", reader.source_name(),
                             sol.converged ? "flowing" : "failed", sol.message, scene.n_x, scene.n_z,
                             sol.ranks, sol.seconds);
    const FlowBalance b = flow2d_balance(sol);
    if (scene.polar) {
      const ShearZone z = fit_shear_zone(sol);
      if (z.fitted)
        std::cout << fmt::format("  surface shear zone: r_c = {:.6g}, W = {:.4g} ({})\n", z.r_c, z.W,
                                 z.message);
      std::cout << fmt::format("  torque: driven {:.6g}, resisting {:.6g}, balance error {:.1e}\n", b.driven,
                               b.resisting, b.balance_error);
    } else {
      std::cout << fmt::format(
          "  force: driving {:.6g} = base {:.6g} + sidewalls {:.6g} (balance error {:.1e})\n", b.driving,
          b.base, b.sidewalls, b.balance_error);
    }
    std::cout << fmt::format("  wrote {}\n", std::filesystem::path(a.out).string());
  }
  return kExitOk;
}

int run_solve(const SolveArgs& a) {
  ParamReader reader =
      a.scene.empty() ? ParamReader::from_string(embedded_scene("shear_cell_frictional"),
                                                 "<embedded default: data/scenes/shear_cell_frictional.toml>")
                      : ParamReader::from_file(a.scene);
  for (const auto& s : a.sets) reader.apply_override(s);
  // 2D fields have their own scene reader and outputs (field.vtr, field.csv, field.png).
  if (reader.has("scene.geometry") && reader.get_string("scene.geometry") == "field2d")
    return run_solve2d(reader, a);
  if (reader.has("scene.geometry") && is_flow2d_geometry(reader.get_string("scene.geometry")))
    return run_solve_flow(reader, a);
  const Scene scene = read_scene(reader);
  reader.finish();
  io::check_output_folder(a.out);  // before the solve: -o naming a file is bad input

  const Solution1D sol = solve_scene(scene);
  const BulkAnalysis bulk = analyse_bulk(scene, sol);
  const auto summary = summary_json(scene, reader.resolved(), sol, bulk);

  const std::filesystem::path out(a.out);
  std::vector<std::string> warnings;
  app::write_solve1d(out, sol, summary, reader.source_name(), !a.no_plot, warnings);
  for (const auto& w : warnings) warn(w);
  if (!a.quiet) {
    std::cout << fmt::format("{}: {} ({})\n", reader.source_name(), to_string(sol.status), sol.message);
    // The incline's moving boundary is its free surface, and its unit sqrt(g d) (docs/sweeps.md).
    if (sol.status == FlowStatus::Flowing && std::string(to_string(scene.geometry)) == "incline")
      std::cout << fmt::format("  surface velocity u_s = {:.10g} (sqrt(g d))\n", sol.wall_velocity);
    else if (sol.status == FlowStatus::Flowing)
      std::cout << fmt::format("  wall velocity U_w = {:.10g}\n", sol.wall_velocity);
    if (bulk.has_fit)
      std::cout << fmt::format(
          "  bulk fit: ell = {:.6g} +- {:.2g}, gamma_dot_inf = {:.6g} +- {:.2g}; analytic ell = {:.6g}{}{}\n",
          bulk.fit.ell, bulk.fit.ell_err, bulk.fit.gamma_dot_inf, bulk.fit.gamma_dot_inf_err,
          bulk.analytic_ell, bulk.linear_regime ? "" : "  [bulk edge outside the linear window]",
          // summary.json's flag, on the console too: such an ell is no relaxation length.
          bulk.fit.degenerate ? "  [degenerate: ell > H/2 or errors not finite]" : "");
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  return kExitOk;
}
}  // namespace

Subcommand add_solve_command(CLI::App& app) {
  auto args = std::make_shared<SolveArgs>();
  CLI::App* sub = app.add_subcommand(
      "solve", "Solve the 1D non-local law for a scene (profile.csv, summary.json, profile.png)");
  sub->add_option("scene", args->scene,
                  "Scene file (TOML); without one, the embedded default (the paper's frictional shear cell)");
  sub->add_option("-o,--out", args->out, "Output folder")->capture_default_str();
  sub->add_option("--set", args->sets, "Override a scene key: section.key=value (repeatable)")
      ->allow_extra_args(false);
  sub->add_flag("--no-plot", args->no_plot, "Do not make profile.png");
  sub->add_flag("-q,--quiet", args->quiet, "Print nothing on success");
  return {sub, [args] { return run_solve(*args); }};
}

}  // namespace nlrheo::cli
