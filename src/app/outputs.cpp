// The output folders of `nlrheo solve` and `nlrheo sweep` (include/nlrheo/app/outputs.hpp).
#include "nlrheo/app/outputs.hpp"

#include <cmath>
#include <initializer_list>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/solvers/report.hpp"

namespace nlrheo::app {

namespace fs = std::filesystem;

namespace {
// profile.meta.toml: the metadata `nlrheo calibrate` and `nlrheo predict` read beside a measured
// profile (include/nlrheo/calibration/profile_inputs.hpp), so a solved shear cell goes straight
// back into them (docs/outputs.md#profile-meta). Built from the summary's resolved scene, which is
// what was solved. Only the shear cell: the forward model of a measured profile is that cell.
std::string profile_meta_toml(const nlohmann::json& summary) {
  if (summary.value("geometry", "") != "shear_cell" || !summary.contains("scene")) return {};
  const nlohmann::json& c = summary["scene"]["cell"];
  const bool table = c.contains("pressure_profile") && c["pressure_profile"].is_string() &&
                     !c["pressure_profile"].get<std::string>().empty();
  return fmt::format(
      "# nlrheo solve {} ({}): the metadata of profile.csv for nlrheo calibrate and nlrheo predict\n"
      "file = \"profile.csv\"\nformat = \"csv\"\n"
      "tau = {:.17g}\nP_b = {:.17g}\nH = {:.17g}\nDelta = {:.17g}\n"
      "z_column = \"z\"\nvelocity_column = \"u\"\n{}",
      kVersion, kGitRevision, std::fabs(summary["tau"].get<double>()), c["P_b"].get<double>(),
      c["H"].get<double>(), c["Delta"].get<double>(),
      // The pressure the solve used: its table as the profile's P column, else the analytic
      // buffer profile of P_b and P_w.
      table ? std::string("pressure_column = \"P\"\n")
            : fmt::format("P_w = {:.17g}\n", c["P_w"].get<double>()));
}
// A failed solve: the folder keeps only its diagnostics (summary.json); the outputs an earlier
// solve left there are removed, so nothing stale sits beside them. Written by the writing rank;
// every rank throws.
[[noreturn]] void fail_with_summary(const fs::path& out, std::initializer_list<const char*> outputs,
                                    const nlohmann::json& summary, const std::string& message, bool writer) {
  if (writer) {
    io::ensure_directory(out);
    for (const char* name : outputs) fs::remove(out / name);
    io::write_file_atomic(out / "summary.json", io::to_json_text(summary));
  }
  throw SolverError(fmt::format("{} (diagnostics in {})", message, (out / "summary.json").string()));
}
}  // namespace

void write_solve1d(const fs::path& out, const Solution1D& sol, const nlohmann::json& summary,
                   const std::string& source_name, bool plot, std::vector<std::string>& warnings) {
  io::ensure_directory(out);
  nlohmann::json s = summary;
  s["source"] = source_name;  // what profile.csv's comment line said before (docs/outputs.md)
  if (sol.status == FlowStatus::Failed)
    fail_with_summary(out, {"profile.csv", "profile.meta.toml", "profile.png"}, s, sol.message, true);
  io::CsvTable table = profile_table(sol);
  if (!sol.g.empty()) table.add("g", sol.g);  // NGF's fluidity; gradient-model tables are unchanged
  io::write_file_atomic(out / "profile.csv", table.to_text());
  if (const std::string meta = profile_meta_toml(summary); !meta.empty())
    io::write_file_atomic(out / "profile.meta.toml", meta);
  else fs::remove(out / "profile.meta.toml");  // an earlier shear cell's, in a reused folder
  io::write_file_atomic(out / "summary.json", io::to_json_text(s));
  if (plot) {
    const auto r = io::run_plot("profile", {(out / "profile.csv").string(), (out / "summary.json").string(),
                                            (out / "profile.png").string()});
    if (!r.ok) warnings.push_back(r.message);
  }
}

void write_solve2d(const fs::path& out, const Scene2D& scene, const Solution2D& sol,
                   const nlohmann::json& summary, const std::string& source_name, bool plot,
                   std::vector<std::string>& warnings) {
  const bool writer = output_rank();
  nlohmann::json s = summary;
  s["source"] = source_name;
  if (sol.status == Status2D::Failed)
    fail_with_summary(out, {"field.vtr", "field.csv", "field.png"}, s, sol.message, writer);
  if (!writer) return;
  io::ensure_directory(out);
  io::write_file_atomic(out / "field.vtr", field_vtr(sol));
  io::write_file_atomic(out / "field.csv", field_table(sol).to_text());
  s["field_csv"] = fmt::format("node (i, j) in data row j * n_x + i (n_x = {}, n_z = {}): x varies fastest",
                               scene.field.n_x, scene.field.n_z);
  io::write_file_atomic(out / "summary.json", io::to_json_text(s));
  if (plot) {
    const auto r = io::run_plot("field", {(out / "field.csv").string(), (out / "summary.json").string(),
                                          (out / "field.png").string()});
    if (!r.ok) warnings.push_back(r.message);
  }
}

Solved2D solve2d_into(ParamReader& reader, const fs::path& out, bool plot,
                      std::vector<std::string>& warnings) {
  Solved2D r{read_scene2d(reader), {}};
  reader.finish();
  r.solution = solve_scene2d(r.scene);
  write_solve2d(out, r.scene, r.solution, summary2d_json(r.scene, reader.resolved(), r.solution),
                reader.source_name(), plot, warnings);
  return r;
}

SolvedFlow solve_flow2d_into(ParamReader& reader, const fs::path& out, bool plot,
                             std::vector<std::string>& warnings, bool progress) {
  SolvedFlow r(read_flow2d(reader));
  reader.finish();
  r.scene.solver.progress = progress;
  r.solution = solve_flow2d(r.scene);
  write_flow2d(out, r.solution, flow2d_summary(r.solution, reader.resolved()), plot, warnings);
  return r;
}

void write_flow2d(const fs::path& out, const FlowSolution& sol, const nlohmann::json& summary, bool plot,
                  std::vector<std::string>& warnings) {
  const bool writer = output_rank();
  if (!sol.converged)
    fail_with_summary(out, {"field.vtr", "field.csv", "surface.csv", "field.png"}, summary, sol.message,
                      writer);
  if (!writer) return;
  io::ensure_directory(out);
  io::write_file_atomic(out / "field.vtr", flow2d_vtr(sol));
  io::write_file_atomic(out / "field.csv", flow2d_field_table(sol).to_text());
  io::write_file_atomic(out / "surface.csv", flow2d_surface_table(sol).to_text());
  io::write_file_atomic(out / "summary.json", io::to_json_text(summary));
  if (plot) {
    const auto p = io::run_plot("flow2d", {(out / "field.csv").string(), (out / "surface.csv").string(),
                                           (out / "summary.json").string(), (out / "field.png").string()});
    if (!p.ok) warnings.push_back(p.message);
  }
}

nlohmann::json sweep_summary(const SweepResult& r, std::size_t values, const nlohmann::json& resolved_first) {
  int failed = 0, flowing = 0, stat = 0, transitions = 0;
  for (const auto& row : r.rows) {
    failed += row.status == "failed";
    flowing += row.status == "flowing";
    stat += row.status == "static";
    transitions += row.status == "transition";
  }
  nlohmann::json j;
  j["param"] = r.param;
  j["values"] = values;
  j["rows"] = {{"flowing", flowing}, {"static", stat}, {"failed", failed}, {"transition", transitions}};
  j["solves"] = r.solves;
  j["seconds"] = r.seconds;
  j["divergence_exponent"] = {
      {"below", r.exponent_below},
      {"points_below", r.exponent_points_below},
      {"above", r.exponent_above},
      {"points_above", r.exponent_points_above},
      {"expected", -0.5},
      {"note", "slope of ln(fitted ell) vs ln|Y - 1|; -1/2 in linear response (small buffers)"}};
  j["scene_first_value"] = resolved_first;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  return j;
}

void write_sweep(const fs::path& out, const SweepResult& r, const nlohmann::json& summary, bool plot,
                 std::vector<std::string>& warnings) {
  io::ensure_directory(out);
  io::write_file_atomic(out / "sweep.csv", sweep_csv(r));
  io::write_file_atomic(out / "sweep.json", io::to_json_text(summary));
  if (plot) {
    const auto p = io::run_plot(
        "sweep", {(out / "sweep.csv").string(), (out / "sweep.json").string(), (out / "sweep.png").string()});
    if (!p.ok) warnings.push_back(p.message);
  }
}

}  // namespace nlrheo::app
