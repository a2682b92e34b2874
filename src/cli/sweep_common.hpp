#pragma once
// What `nlrheo sweep` and `nlrheo threshold` share: the options, the scene text, the values of a
// key and the scene at given values of keys (docs/sweeps.md).
#include <string>
#include <utility>
#include <vector>

#include "nlrheo/core/param_reader.hpp"

namespace nlrheo::cli {

struct SweepArgs {
  std::string scene, out = "out-sweep";
  std::vector<std::string> params;  // one key, or two: the first the rows, the last continued within a row
  std::vector<double> from, to;
  std::vector<int> steps;
  std::vector<double> values;
  std::vector<std::string> sets;
  int jobs = 1;
  bool log_spacing = false, no_plot = false, quiet = false, no_fit = false, warm_fit = false;
};

/// The scene file's text and its name for messages; the embedded shear cell without a file.
struct SceneSource {
  std::string text, source;
};
SceneSource scene_source(const std::string& path);

/// `steps` values from `from` to `to` (geometric with `log`), checked as today's sweep does:
/// steps >= 1, --log needs positive ends, and the rows must fit in memory (exit 2 otherwise).
std::vector<double> range_values(double from, double to, int steps, bool log);

/// The scene's reader with the --set overrides and then each key = value (origin "--param",
/// values printed with the shortest digits that read back, so messages show 0.9).
ParamReader reader_at(const SceneSource& s, const std::vector<std::string>& sets,
                      const std::vector<std::pair<std::string, double>>& at);

/// The geometry named by the scene (with its --set overrides); "" when it names none.
std::string scene_geometry(const SceneSource& s, const std::vector<std::string>& sets);

/// Numbers as sweep.csv writes them: 17 significant digits, blank when not finite.
std::string csv_number(double x);

/// The two-key sweep (sweep_grid.cpp), the coupled flows' (sweep_flow2d.cpp) and field2d's
/// (sweep_field2d.cpp).
int run_grid_sweep(const SweepArgs& a, const SceneSource& s);
int run_flow2d_sweep(const SweepArgs& a, const SceneSource& s, const std::vector<double>& values);
int run_field2d_sweep(const SweepArgs& a, const SceneSource& s, const std::vector<double>& values);

}  // namespace nlrheo::cli
