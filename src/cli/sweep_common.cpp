// What `nlrheo sweep` and `nlrheo threshold` share (sweep_common.hpp).
#include "sweep_common.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/app/resources.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/scene/default_scenes.hpp"

namespace nlrheo::cli {

SceneSource scene_source(const std::string& path) {
  if (path.empty())
    return {std::string(embedded_scene("shear_cell_frictional")),
            "<embedded default: data/scenes/shear_cell_frictional.toml>"};
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("scene file '{}': not found or not readable", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return {ss.str(), path};
}

std::vector<double> range_values(double from, double to, int steps, bool log) {
  if (steps < 1) throw InputError(fmt::format("--steps = {}: must be >= 1 (or give --values)", steps));
  if (log && !(from > 0 && to > 0))
    throw InputError(fmt::format("--log: --from and --to must be > 0 (got {} and {})", from, to));
  // Before the values are made: --steps 100000000 is refused, not a std::bad_alloc.
  app::check_sweep_memory("--steps", static_cast<std::uint64_t>(steps), 0);
  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(steps));
  for (int k = 0; k < steps; ++k) {
    const double t = steps == 1 ? 0.0 : static_cast<double>(k) / (steps - 1);
    const double v = log ? from * std::pow(to / from, t) : from + (to - from) * t;
    // The grid's arithmetic leaves rounding in the last digits (0.6 + 0.3 = 0.8999999999999999):
    // 15 significant digits are the value meant, and print as the user wrote it (0.9).
    values.push_back(std::stod(fmt::format("{:.15g}", v)));
  }
  return values;
}

ParamReader reader_at(const SceneSource& s, const std::vector<std::string>& sets,
                      const std::vector<std::pair<std::string, double>>& at) {
  ParamReader r = ParamReader::from_string(s.text, s.source);
  for (const auto& set : sets) r.apply_override(set);
  // The shortest digits that read back as v: messages then show the value as given (0.9).
  for (const auto& [key, v] : at) r.apply_override(fmt::format("{}={}", key, v), "--param");
  return r;
}

std::string scene_geometry(const SceneSource& s, const std::vector<std::string>& sets) {
  ParamReader r = reader_at(s, sets, {});
  return r.has("scene.geometry") ? r.get_string("scene.geometry") : std::string();
}

std::string csv_number(double x) { return std::isfinite(x) ? fmt::format("{:.17g}", x) : std::string(); }

}  // namespace nlrheo::cli
