// The memory a run may use; see include/nlrheo/core/memory.hpp.
#include "nlrheo/core/memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>

#include <fmt/format.h>

namespace nlrheo {

std::uint64_t available_memory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  std::uint64_t have =
      pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 0;
  // A limit set on the process (ulimit -v, -d) is as real as the machine's size.
  for (int resource : {RLIMIT_AS, RLIMIT_DATA}) {
    rlimit l{};
    if (::getrlimit(resource, &l) == 0 && l.rlim_cur != RLIM_INFINITY) {
      const auto cap = static_cast<std::uint64_t>(l.rlim_cur);
      have = have == 0 ? cap : std::min(have, cap);
    }
  }
  return have;
}

std::string memory_shortfall(std::uint64_t bytes, const std::string& how) {
  const std::uint64_t have = available_memory();
  if (have == 0 || bytes <= have) return {};
  auto gb = [](std::uint64_t b) { return fmt::format("{:.3g} GB", static_cast<double>(b) / 1e9); };
  return fmt::format("needs about {} ({}), more than the {} of memory this process can have", gb(bytes), how,
                     gb(have));
}

}  // namespace nlrheo
