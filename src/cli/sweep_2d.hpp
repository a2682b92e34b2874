#pragma once
// The one-key sweep of a 2D scene (field2d, split_bottom, channel; docs/sweeps.md#2d): what a
// geometry gives the driver (sweep_2d.cpp), which reads nothing and solves nothing itself.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

/// Runs the sweep (values in order, each from the last with --jobs 1; independent cold solves
/// in --jobs processes otherwise) and writes sweep.csv, sweep.json and sweep.png.
int run_2d_sweep(const SweepArgs& a, const std::vector<double>& values, const Sweep2DModel& model);

}  // namespace nlrheo::cli
