#pragma once
// The one-key sweep of a 2D scene (field2d, split_bottom, channel; docs/sweeps.md#2d): what a
// geometry gives the driver (sweep_2d.cpp), which reads nothing and solves nothing itself.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "sweep_common.hpp"

namespace nlrheo::cli {

/// One value's solve: its line of sweep.csv (the swept key's value, then the status "flowing",
/// "static" or "failed", then the model's columns; with the newline), and the unknowns the next
/// value may start from (empty: none).
struct Sweep2DRow {
  std::string line;
  std::vector<double> state;
};

struct Sweep2DModel {
  std::string geometry;     ///< sweep.json's `geometry`
  std::string columns;      ///< sweep.csv's header after the swept key
  nlohmann::json resolved;  ///< the first value's resolved scene
  /// Solves value k from `start` (nullptr: its own cold start). Collective under MPI.
  std::function<Sweep2DRow(std::size_t k, const std::vector<double>* start)> solve;
  /// Extrapolate the start linearly in the swept key from the last two converged states (a
  /// secant predictor) instead of taking the last state as it is.
  bool secant_predictor = false;
};

/// What every 2D sweep does first: refuse the sinh-fit flags, then read every value's scene with
/// `read(ParamReader&)` (so validating it) before any work or output; a bad value is exit 2
/// naming it. The first value's resolved scene goes to `model.resolved`.
template <class Read>
auto read_2d_values(const SweepArgs& a, const SceneSource& src, const std::vector<double>& values, Read read,
                    Sweep2DModel& model) {
  const std::string& param = a.params.front();
  if (a.no_fit || a.warm_fit)
    throw InputError(fmt::format("{}: a 2D sweep has no sinh fit", a.no_fit ? "--no-fit" : "--warm-fit"));
  std::vector<decltype(read(std::declval<ParamReader&>()))> scenes;
  scenes.reserve(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    try {
      ParamReader r = reader_at(src, a.sets, {{param, values[k]}});
      scenes.push_back(read(r));
      r.finish();
      if (model.resolved.is_null()) model.resolved = r.resolved();
    } catch (const InputError& e) {
      const std::string what = e.what();
      if (values.size() == 1 || what.find("--param") != std::string::npos) throw;
      throw InputError(
          fmt::format("at {} = {} (value {} of {}): {}", param, values[k], k + 1, values.size(), what));
    }
  }
  return scenes;
}

/// Runs the sweep (values in order, each from the last with --jobs 1; independent cold solves
/// in --jobs processes otherwise) and writes sweep.csv, sweep.json and sweep.png.
int run_2d_sweep(const SweepArgs& a, const std::vector<double>& values, const Sweep2DModel& model);

}  // namespace nlrheo::cli
