// Which W-lane kernel set runs (kernel.hpp): the widest the CPU supports, chosen once per
// process; tests and benchmarks may select another (dem::select_kernel_isa). Since every set
// gives bit-identical results, the choice changes only the speed.
#include <atomic>
#include <string>
#include <vector>

#include "kernel.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {
namespace detail {

const KernelChoice* kernel_sets(std::size_t& count) {
  static const std::vector<KernelChoice> sets = [] {
    std::vector<KernelChoice> v;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    // libgcc's checks include the operating system's support for the wider registers (XCR0).
    __builtin_cpu_init();
    v.push_back({&kAvx512Kernels, __builtin_cpu_supports("avx512f") != 0});
    v.push_back({&kAvx2Kernels, __builtin_cpu_supports("avx2") != 0});
#endif
    v.push_back({&kBaselineKernels, true});
    return v;
  }();
  count = sets.size();
  return sets.data();
}

namespace {
std::atomic<const KernelSet*>& selected() {
  static std::atomic<const KernelSet*> s{nullptr};
  return s;
}
}  // namespace

const KernelSet& active_kernels() {
  const KernelSet* k = selected().load(std::memory_order_acquire);
  if (k != nullptr) return *k;
  std::size_t n = 0;
  const KernelChoice* sets = kernel_sets(n);
  for (std::size_t q = 0; q < n; ++q)
    if (sets[q].supported) {
      k = sets[q].set;
      break;
    }
  selected().store(k, std::memory_order_release);
  return *k;
}

}  // namespace detail

std::vector<std::string> kernel_isas() {
  std::size_t n = 0;
  const detail::KernelChoice* sets = detail::kernel_sets(n);
  std::vector<std::string> names;
  for (std::size_t q = 0; q < n; ++q)
    if (sets[q].supported) names.emplace_back(sets[q].set->name);
  return names;
}

std::string kernel_isa() { return detail::active_kernels().name; }

bool select_kernel_isa(const std::string& name) {
  std::size_t n = 0;
  const detail::KernelChoice* sets = detail::kernel_sets(n);
  for (std::size_t q = 0; q < n; ++q)
    if (sets[q].supported && name == sets[q].set->name) {
      detail::selected().store(sets[q].set, std::memory_order_release);
      return true;
    }
  return false;
}

}  // namespace nlrheo::dem
