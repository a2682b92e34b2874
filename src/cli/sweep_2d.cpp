// The driver of a 2D scene's one-key sweep (sweep_2d.hpp): continuation with --jobs 1, a
// process pool otherwise, then sweep.csv, sweep.json and sweep.png written by the output rank.
#include "sweep_2d.hpp"

#include <chrono>
#include <filesystem>
#include <iostream>

#include <unistd.h>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "process_pool.hpp"

namespace nlrheo::cli {

namespace {
// A line's status column, the second: "flowing", "static" or "failed".
std::string_view status_of(std::string_view line) {
  const std::size_t a = line.find(',');
  if (a == std::string_view::npos) return {};
  const std::size_t b = line.find(',', a + 1);
  return line.substr(a + 1, b == std::string_view::npos ? std::string_view::npos : b - a - 1);
}
}  // namespace

int run_2d_sweep(const SweepArgs& a, const std::vector<double>& values, const Sweep2DModel& model) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string& param = a.params.front();
  const bool tty = ::isatty(STDERR_FILENO) && !a.quiet;
  auto progress = [&](std::size_t done, std::size_t total) {
    if (tty) std::cerr << fmt::format("\r  sweep {:4d}/{:<4d} of {}", done, total, param) << std::flush;
  };
  std::vector<std::string> lines;
  if (a.jobs == 1) {
    // Continuation: each value starts from the last converged one (or the secant through the last
    // two); a state of another size (a changed grid) is not a start.
    std::vector<double> last, before;
    double v_last = 0, v_before = 0;
    for (std::size_t k = 0; k < values.size(); ++k) {
      std::vector<double> start;
      if (!last.empty())
        start = model.secant_predictor && !before.empty()
                    ? secant_start(before, v_before, last, v_last, values[k])
                    : last;
      Sweep2DRow row = model.solve(k, start.empty() ? nullptr : &start);
      const bool ok = status_of(row.line) != "failed";
      lines.push_back(std::move(row.line));
      if (ok && !row.state.empty()) {
        if (row.state.size() != last.size()) before.clear();
        else before = std::move(last), v_before = v_last;
        last = std::move(row.state), v_last = values[k];
      }
      progress(k + 1, values.size());
    }
  } else {
    lines = run_tasks(
        values.size(), a.jobs, [&](std::size_t k) { return model.solve(k, nullptr).line; },
        [&](std::size_t k) { return fmt::format("{} = {}", param, values[k]); }, progress);
  }
  if (tty) std::cerr << "\n";

  std::string csv = param + "," + model.columns + "\n";
  int flowing = 0, stat = 0, failed = 0;
  for (const std::string& l : lines) {
    csv += l;
    const std::string_view status = status_of(l);
    flowing += status == "flowing", stat += status == "static", failed += status == "failed";
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j;
  j["param"] = param;
  j["geometry"] = model.geometry;
  j["values"] = values.size();
  j["rows"] = {{"flowing", flowing}, {"static", stat}, {"failed", failed}, {"transition", 0}};
  j["seconds"] = seconds;
  j["jobs"] = a.jobs;
  j["continuation"] = a.jobs == 1;
  j["scene_first_value"] = model.resolved;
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
          "{} values of {} ({}) in {:.3f} s ({} jobs{}): {} flowing, {} static, {} failed\n  wrote {}\n",
          values.size(), param, model.geometry, seconds, a.jobs,
          a.jobs == 1 ? ", each value from the last" : "", flowing, stat, failed, out.string());
  }
  if (failed > 0)
    throw SolverError(
        fmt::format("{} of {} values failed (see {})", failed, values.size(), (out / "sweep.csv").string()));
  return kExitOk;
}

}  // namespace nlrheo::cli
