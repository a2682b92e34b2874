// Opening the PETSc module (petsc_module.hpp) and the public functions that forward to it.
// PETSc-free: this file is in nlrheo_solvers, which neither links PETSc nor MPI.
#include "petsc_module.hpp"

#include <dlfcn.h>
#include <pthread.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/trace.hpp"

namespace nlrheo {

namespace petsc_module {

namespace {
namespace fs = std::filesystem;
constexpr const char* kFileName = "libnlrheo_petsc.so";

std::atomic<const Table*> loaded_table{nullptr};

char** restart_argv = nullptr;  // set by allow_restart_with_malloc_tuning, cleared in forked children

// glibc's malloc for PETSc's large, short-lived arrays: transparent huge pages (fewer page faults
// and TLB misses) and freed memory kept for the next grid level instead of trimmed (measured in
// docs/numerics.md#huge-pages; the trim threshold alone or hugetlb alone gave much less).
constexpr const char* kMallocTuning = "glibc.malloc.hugetlb=1:glibc.malloc.trim_threshold=4294967296";

/// Starts the program again with kMallocTuning in GLIBC_TUNABLES (see petsc_module.hpp); returns
/// when that is not wanted or exec fails (the solve then runs in this process as it is).
void restart_with_malloc_tuning() {
  if (restart_argv == nullptr || malloc_huge_pages()) return;
  if (const char* v = std::getenv("NLRHEO_MALLOC_TUNING"); v != nullptr && std::strcmp(v, "0") == 0) return;
  const char* old = std::getenv("GLIBC_TUNABLES");
  const std::string tunables =
      (old != nullptr && *old != '\0') ? std::string(old) + ":" + kMallocTuning : std::string(kMallocTuning);
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  std::fflush(stdout), std::fflush(stderr);
  execv("/proc/self/exe", restart_argv);
  // exec failed: go on without, and do not try again.
  if (old != nullptr) setenv("GLIBC_TUNABLES", old, 1);
  else unsetenv("GLIBC_TUNABLES");
  restart_argv = nullptr;
}

// Where the module may be, in the order tried (petsc_module.hpp).
std::vector<fs::path> candidates() {
  std::vector<fs::path> paths;
  if (const char* env = std::getenv("NLRHEO_PETSC_MODULE"); env != nullptr && *env != '\0')
    paths.emplace_back(env);
  Dl_info info{};
  // The binary this code is part of: the program, the Python extension or a test.
  if (dladdr(reinterpret_cast<void*>(&candidates), &info) != 0 && info.dli_fname != nullptr) {
    std::error_code ec;
    const fs::path self = fs::canonical(info.dli_fname, ec);
    if (!ec) {
      paths.push_back(self.parent_path() / kFileName);
      paths.push_back(self.parent_path().parent_path() / "lib" / "nlrheo" / kFileName);
    }
  }
#ifdef NLRHEO_PETSC_MODULE_INSTALLED
  paths.emplace_back(NLRHEO_PETSC_MODULE_INSTALLED);
#endif
#ifdef NLRHEO_PETSC_MODULE_BUILT
  paths.emplace_back(NLRHEO_PETSC_MODULE_BUILT);
#endif
  return paths;
}

const Table* open_module() {
  std::string tried;
  for (const fs::path& p : candidates()) {
    std::error_code ec;
    if (!fs::exists(p, ec)) {
      tried += fmt::format("\n  {}: no such file", p.string());
      continue;
    }
    // RTLD_LOCAL: the module's copies of nlrheo's own code stay its own.
    void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      tried += fmt::format("\n  {}: {}", p.string(), dlerror());
      continue;
    }
    using Entry = const Table* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, "nlrheo_petsc_module_table"));
    const Table* t = entry != nullptr ? entry() : nullptr;
    if (t == nullptr || t->abi_version != kAbiVersion || t->size != sizeof(Table)) {
      tried +=
          fmt::format("\n  {}: not the PETSc module of this build (another version of nlrheo?)", p.string());
      continue;  // never closed: its static objects may have run
    }
    t->attach(&trace_line);
    return t;
  }
  throw ExternalError(
      fmt::format("the PETSc module {} (2D solvers, MPI) could not be loaded; tried:{}\n(set "
                  "NLRHEO_PETSC_MODULE to its path)",
                  kFileName, tried));
}
}  // namespace

const Table& table() {
  // A mutex rather than std::call_once: a failed load throws, and the next call tries again.
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  if (loaded_table.load() == nullptr) {
    restart_with_malloc_tuning();
    loaded_table = open_module();
  }
  return *loaded_table.load();
}

bool loaded() { return loaded_table != nullptr; }

void allow_restart_with_malloc_tuning(char** argv) {
  restart_argv = argv;
  static const bool once = [] {
    pthread_atfork(nullptr, nullptr, [] { restart_argv = nullptr; });
    return true;
  }();
  (void)once;
}

bool malloc_huge_pages() {
  const char* t = std::getenv("GLIBC_TUNABLES");
  return t != nullptr && std::strstr(t, "glibc.malloc.hugetlb=1") != nullptr;
}

bool alone_and_uninitialized() {
  if (const Table* t = loaded_table.load(); t != nullptr && t->initialized()) return false;
  for (const char* launcher_variable : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(launcher_variable) != nullptr) return false;
  return true;
}

}  // namespace petsc_module

// The public entry points of the 2D solvers (solve2d.hpp, flow2d.hpp): in the module.
Solution2D solve_scene2d(const Scene2D& scene, bool on_world, const std::vector<double>* start,
                         Solver2DContext* context) {
  return petsc_module::table().solve_scene2d(scene, on_world, start, context);
}

// A state exists only once a solve made it, so the module is loaded then.
Solver2DContext::~Solver2DContext() {
  if (state_ != nullptr) petsc_module::table().destroy_solver2d_state(state_);
}

FlowSolution solve_flow2d(const FlowScene& scene, bool on_world, const std::vector<double>* start) {
  return petsc_module::table().solve_flow2d(scene, on_world, start);
}

bool output_rank() { return petsc_module::table().output_rank(); }

void allow_restart_with_malloc_tuning(char** argv) { petsc_module::allow_restart_with_malloc_tuning(argv); }

std::string petsc_module_path() {
  for (const auto& p : petsc_module::candidates()) {
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p.string();
  }
  return "";
}

}  // namespace nlrheo
