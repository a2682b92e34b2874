#pragma once
/// The memory a run may use, so that a size beyond it is refused as bad input before anything is
/// allocated (exit 2, the estimate in the message), not met as std::bad_alloc or the kernel's OOM
/// killer halfway through (issue 28: `grid.n = 1e8`, `sweep --steps 100000000`). The estimates
/// themselves belong to what allocates: scene/scene.hpp (a 1D solve), app/resources.hpp (a sweep).
#include <cstdint>
#include <string>

namespace nlrheo {

/// The memory this process can have, in bytes: the machine's physical memory, or less under a
/// limit on the process (ulimit -v or -d). 0 if unknown.
std::uint64_t available_memory();

/// "needs about X GB (`how`), more than the Y GB of memory this process can have" when `bytes`
/// exceed available_memory(); empty when they fit (or the memory is unknown).
std::string memory_shortfall(std::uint64_t bytes, const std::string& how);

}  // namespace nlrheo
