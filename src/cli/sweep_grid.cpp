// `nlrheo sweep SCENE --param A --from .. --to .. --steps .. --param B --from .. --to .. --steps ..`:
// a map over two keys (docs/sweeps.md#two-keys). Each value of A is a row: the one-key sweep of B
// at that A (continuation along B, the static/flowing threshold located within the row as a
// "transition" line), rows run in up to --jobs processes (process_pool.hpp). sweep.csv is the
// one-key table with A's column in front; sweep.json the counts; sweep.png the phase diagram.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <unistd.h>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/sweep.hpp"
#include "process_pool.hpp"
#include "sweep_common.hpp"

namespace nlrheo::cli {

namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) f.push_back(field);
  if (!line.empty() && line.back() == ',') f.emplace_back();
  return f;
}
}  // namespace

int run_grid_sweep(const SweepArgs& a, const SceneSource& src) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string &A = a.params[0], &B = a.params[1];
  if (A == B) throw InputError(fmt::format("--param: the two keys must differ (both {})", A));
  const std::string geometry = scene_geometry(src, a.sets);
  if (is_flow2d_geometry(geometry) || geometry == "field2d")
    throw InputError(
        fmt::format("--param: two keys on geometry = \"{}\" are not supported; sweep one key "
                    "(each value is a 2D solve)",
                    geometry));
  const std::vector<double> va = range_values(a.from[0], a.to[0], a.steps[0], a.log_spacing);
  const std::vector<double> vb = range_values(a.from[1], a.to[1], a.steps[1], a.log_spacing);
  const std::uint64_t points = static_cast<std::uint64_t>(va.size()) * vb.size();
  app::check_sweep_memory("--steps", points, 0);  // the map's scenes, before they are read

  // Every point's scene is read (and so validated) before any work or output.
  std::vector<std::vector<Scene>> scenes(va.size());
  nlohmann::json resolved;
  auto read_at = [&](double x, double y) {
    ParamReader r = reader_at(src, a.sets, {{A, x}, {B, y}});
    Scene scene = read_scene(r);
    r.finish();
    if (resolved.is_null()) resolved = r.resolved();
    return scene;
  };
  for (std::size_t i = 0; i < va.size(); ++i) {
    scenes[i].reserve(vb.size());
    for (std::size_t j = 0; j < vb.size(); ++j) {
      try {
        scenes[i].push_back(read_at(va[i], vb[j]));
      } catch (const InputError& e) {
        throw InputError(fmt::format("at {} = {}, {} = {}: {}", A, va[i], B, vb[j], e.what()));
      }
    }
  }
  io::check_output_folder(a.out);
  app::check_sweep_memory("--param", points,
                          solve1d_bytes(scenes.front().front().n) * static_cast<std::uint64_t>(a.jobs));

  // One row: the one-key sweep of B at A = va[i], each line with A's value in front.
  auto row = [&](std::size_t i) {
    SweepOptions opt;
    if (a.no_fit) opt.analysis = SweepAnalysis::NoFit;
    opt.warm_fit = a.warm_fit;
    std::size_t next = 0;  // the sweep asks for the values in order; halving's values are read
    auto scene_at = [&](double v) {
      if (next < vb.size() && vb[next] == v) return scenes[i][next++];
      for (std::size_t j = 0; j < vb.size(); ++j)
        if (vb[j] == v) return scenes[i][j];
      return read_at(va[i], v);
    };
    const std::string csv = sweep_csv(run_sweep(B, vb, scene_at, opt));
    std::istringstream lines(csv.substr(csv.find('\n') + 1));
    std::string text;
    for (std::string line; std::getline(lines, line);) text += csv_number(va[i]) + "," + line + "\n";
    return text;
  };
  const bool tty = ::isatty(STDERR_FILENO) && !a.quiet;
  const std::vector<std::string> texts = run_tasks(
      va.size(), a.jobs, row, [&](std::size_t i) { return fmt::format("{} = {}", A, va[i]); },
      [&](std::size_t done, std::size_t total) {
        if (tty) std::cerr << fmt::format("\r  sweep row {:4d}/{:<4d} of {}", done, total, A) << std::flush;
      });
  if (tty) std::cerr << "\n";

  SweepResult header;  // no rows: sweep_csv gives the one-key header
  header.param = B;
  std::string csv = A + "," + sweep_csv(header);
  int flowing = 0, stat = 0, failed = 0, transitions = 0;
  long long solves = 0;
  for (const std::string& t : texts) {
    csv += t;
    std::istringstream lines(t);
    for (std::string line; std::getline(lines, line);) {
      const std::vector<std::string> f = split(line);  // A, B, status, Y, newton_iterations, solves, ...
      if (f.size() < 6) continue;
      flowing += f[2] == "flowing", stat += f[2] == "static", failed += f[2] == "failed";
      transitions += f[2] == "transition";
      if (!f[5].empty()) solves += std::stoll(f[5]);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j;
  j["params"] = {A, B};
  j["continued"] = B;
  j["values"] = {{A, va.size()}, {B, vb.size()}};
  j["rows"] = {{"flowing", flowing}, {"static", stat}, {"failed", failed}, {"transition", transitions}};
  j["solves"] = solves;
  j["seconds"] = seconds;
  j["jobs"] = a.jobs;
  j["scene_first_value"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;

  const std::filesystem::path out(a.out);
  io::ensure_directory(out);
  io::write_file_atomic(out / "sweep.csv", csv);
  io::write_file_atomic(out / "sweep.json", io::to_json_text(j));
  if (!a.no_plot) {
    const auto p = io::run_plot("sweep2d", {(out / "sweep.csv").string(), (out / "sweep.json").string(),
                                            (out / "sweep.png").string()});
    if (!p.ok) warn(p.message);
  }
  if (!a.quiet)
    std::cout << fmt::format(
        "{} x {} values of {} x {} in {:.3f} s ({} solves, {} jobs): {} flowing, {} static, {} failed, {} "
        "transitions\n  wrote {}\n",
        va.size(), vb.size(), A, B, seconds, solves, a.jobs, flowing, stat, failed, transitions,
        out.string());
  if (failed > 0)
    throw SolverError(
        fmt::format("{} of {} values failed (see {})", failed, points, (out / "sweep.csv").string()));
  return kExitOk;
}

}  // namespace nlrheo::cli
