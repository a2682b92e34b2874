#pragma once
/// What a sweep holds besides its solves, estimated before it starts, so that `sweep --steps
/// 100000000` is refused with the estimate (exit 2) instead of ending in std::bad_alloc
/// (issue 28). A single solve's estimate is the scene reader's (scene/scene.hpp, grid.n).
#include <cstdint>

namespace nlrheo::app {

/// Bytes a sweep of `values` rows holds: per row its value, its scene, its row and the row's share
/// of sweep.csv and sweep.json.
std::uint64_t sweep_row_bytes(std::uint64_t values);

/// InputError "`what`: needs about X GB (...), more than the Y GB of memory this process can
/// have" when `values` rows and one solve of `solve_bytes` do not fit (core/memory.hpp).
void check_sweep_memory(const char* what, std::uint64_t values, std::uint64_t solve_bytes);

}  // namespace nlrheo::app
