#pragma once
/// The output folders of `nlrheo solve` (1D and 2D) and `nlrheo sweep`, written by one function each so
/// that the command line and the Python module (python/) write the same files to the last byte.
/// Every file is written atomically; nothing here prints.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "nlrheo/solvers/sweep.hpp"

namespace nlrheo::app {

/// profile.csv (its comment names `source_name`), summary.json and, with `plot`, profile.png.
/// A failed solution writes summary.json only (with its diagnostics), removes a profile left by
/// an earlier run, and throws SolverError naming the summary. A failed plot is appended to
/// `warnings`.
void write_solve1d(const std::filesystem::path& out, const Solution1D& sol, const nlohmann::json& summary,
                   const std::string& source_name, bool plot, std::vector<std::string>& warnings);

/// The same for a 2D field (`geometry = "field2d"`): field.vtr, field.csv, summary.json and, with
/// `plot`, field.png, written on the output rank only (under MPI every rank calls it). A failed
/// solution: summary.json only, stale field files removed, SolverError thrown on every rank.
void write_solve2d(const std::filesystem::path& out, const Scene2D& scene, const Solution2D& sol,
                   const nlohmann::json& summary, const std::string& source_name, bool plot,
                   std::vector<std::string>& warnings);

/// `nlrheo solve` of a field2d scene without its printing: reads the scene from `reader` (and
/// finishes it: InputError for any bad or unknown key), solves (collective), writes the folder
/// (write_solve2d). The command line, the tests and the 2D benchmark all call this.
struct Solved2D {
  Scene2D scene;
  Solution2D solution;
};
Solved2D solve2d_into(ParamReader& reader, const std::filesystem::path& out, bool plot,
                      std::vector<std::string>& warnings);

/// `nlrheo solve` of a coupled flow (`geometry = "split_bottom" | "channel"`, scene/flow2d.hpp):
/// reads and finishes the scene, solves (collective), writes field.csv, surface.csv, field.vtr,
/// summary.json and, with `plot`, field.png on the output rank. A failed solve writes summary.json
/// only, removes stale field files, and throws SolverError.
struct SolvedFlow {
  FlowScene scene;
  FlowSolution solution;  ///< its `scene` points at the member above, also after a move
  explicit SolvedFlow(FlowScene s) : scene(std::move(s)) {}
  SolvedFlow(SolvedFlow&& o) noexcept : scene(std::move(o.scene)), solution(std::move(o.solution)) {
    solution.scene = &scene;
  }
  SolvedFlow(const SolvedFlow&) = delete;
  SolvedFlow& operator=(const SolvedFlow&) = delete;
  SolvedFlow& operator=(SolvedFlow&&) = delete;
};
SolvedFlow solve_flow2d_into(ParamReader& reader, const std::filesystem::path& out, bool plot,
                             std::vector<std::string>& warnings, bool progress = false);
/// The files of solve_flow2d_into for a solution already made (the Python module writes its own
/// result with it): the same files, the same failure handling (SolverError when not converged).
void write_flow2d(const std::filesystem::path& out, const FlowSolution& sol, const nlohmann::json& summary,
                  bool plot, std::vector<std::string>& warnings);

/// sweep.json's content: the row counts, solves, seconds, the divergence exponents and the
/// resolved scene of the first value.
nlohmann::json sweep_summary(const SweepResult& r, std::size_t values, const nlohmann::json& resolved_first);

/// sweep.csv, sweep.json and, with `plot`, sweep.png.
void write_sweep(const std::filesystem::path& out, const SweepResult& r, const nlohmann::json& summary,
                 bool plot, std::vector<std::string>& warnings);

}  // namespace nlrheo::app
