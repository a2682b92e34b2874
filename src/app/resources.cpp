// What a sweep holds; see include/nlrheo/app/resources.hpp.
#include "nlrheo/app/resources.hpp"

#include <utility>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/memory.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/sweep.hpp"

namespace nlrheo::app {

namespace {
// A sweep row in sweep.json (nlohmann::json objects of ~20 numbers) and sweep.csv's line.
constexpr std::uint64_t kRowOutputBytes = 2048;
}  // namespace

std::uint64_t sweep_row_bytes(std::uint64_t values) {
  return values * (sizeof(double) + sizeof(std::pair<double, Scene>) + sizeof(SweepRow) + kRowOutputBytes);
}

void check_sweep_memory(const char* what, std::uint64_t values, std::uint64_t solve_bytes) {
  const std::string why = memory_shortfall(
      sweep_row_bytes(values) + solve_bytes,
      fmt::format("{} values at {} bytes each{}", values, sweep_row_bytes(1),
                  solve_bytes > 0
                      ? fmt::format(", and one solve of {:.3g} GB", static_cast<double>(solve_bytes) / 1e9)
                      : std::string()));
  if (!why.empty()) throw InputError(fmt::format("{}: {}", what, why));
}

}  // namespace nlrheo::app
