#pragma once
// The one interface to libnlrheo_petsc.so (docs/architecture.md#petsc-module): the code that
// needs PETSc or MPI (the 2D solvers, the 1D solver's SNES path, ranks) lives in that module,
// opened with dlopen the first time a scene or an MPI launch asks for it, so that the program,
// the Python module and every 1D solve load neither PETSc nor MPI (their ~110 shared libraries
// cost ~50 ms per process). The module exports one C symbol, nlrheo_petsc_module_table, which
// returns the table below. Private to the solvers layer: callers use the public functions
// (solve_scene2d, solve_flow2d, output_rank in solve2d.hpp / flow2d.hpp, Newton1D), which
// forward through it (petsc_module.cpp).
//
// Both sides are built together from this tree, so the table passes C++ types; the module
// carries its own copy of the PETSc-free libraries (hidden: -Wl,--exclude-libs,ALL), and the
// program's trace sink is attached to the module's at load.
#include <cstddef>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "nlrheo/solvers/flow2d.hpp"
#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"

namespace nlrheo::petsc_module {

/// What the 1D SNES path calls back into: Newton1D::Impl, the caller's own discretisation,
/// evaluation counter, convergence rule and trace.
class Newton1DHost {
 public:
  virtual std::size_t size() const = 0;
  virtual int max_iterations() const = 0;
  /// R over [first, last) at s (counted as one evaluation).
  virtual void residual(const double* s, double* R, std::size_t first, std::size_t last) = 0;
  /// The Jacobian's rows [first, last) at s, into tridiagonal().
  virtual void jacobian(const double* s, std::size_t first, std::size_t last) = 0;
  virtual const Tridiagonal& tridiagonal() const = 0;
  /// x = J^-1 b with the last Jacobian (Thomas); false on a zero pivot.
  virtual bool solve_tridiagonal(const double* b, double* x) = 0;
  /// The convergence rule's verdict (a ConvergedReason, numbered as PETSc's).
  virtual int classify(int iteration, double inf, double fnorm, double step_norm, double s_inf) = 0;
  virtual int residual_evaluations() const = 0;
  virtual double last_inf_norm() const = 0;

 protected:
  ~Newton1DHost() = default;
};

/// The residual evaluations a 1D solve may spend (SNES's max_funcs), the same on both paths.
inline constexpr int kNewton1DMaxResiduals = 100000;

/// The SNES solve of the 1D law (newtonls, bt line search, Thomas PCSHELL on one rank).
class Newton1DSnes {
 public:
  virtual ~Newton1DSnes() = default;
  /// From the guess in `s` (overwritten by the last iterate); every field but `backend`.
  virtual NewtonResult solve(std::span<double> s) = 0;
};

// 4: solve_scene2d's context; 5: Solver2DOptions::certifying_step, coarse_operators;
// 6: FlowSolution::Level::preconditioner_builds
inline constexpr int kAbiVersion = 6;

struct Table {
  int abi_version;   ///< kAbiVersion of the module's build
  std::size_t size;  ///< sizeof(Table) of the module's build
  /// Sends the module's trace lines to the caller's sink (trace.hpp).
  void (*attach)(void (*host_trace_line)(std::string_view));
  bool (*initialized)();  ///< PETSc initialised in this process
  int (*world_size)();    ///< ranks of PETSC_COMM_WORLD (initialises PETSc)
  bool (*output_rank)();
  Solution2D (*solve_scene2d)(const Scene2D& scene, bool on_world, const std::vector<double>* start,
                              Solver2DContext* context);
  /// Destroys a Solver2DContext's state (its PETSc objects), made by solve_scene2d.
  void (*destroy_solver2d_state)(Solver2DContext::State* state);
  FlowSolution (*solve_flow2d)(const FlowScene& scene, bool on_world, const std::vector<double>* start);
  std::unique_ptr<Newton1DSnes> (*make_newton1d_snes)(Newton1DHost& host, bool one_rank);
};

/// The module's table, loading the module on first use. ExternalError naming every path tried
/// when it cannot be loaded. Search order: $NLRHEO_PETSC_MODULE, next to the binary holding this
/// code (the program, or the Python extension), <that>/../lib/nlrheo/, the install prefix's
/// lib/nlrheo/, the build tree.
const Table& table();

/// True when the module is loaded (PETSc may be initialised only then).
bool loaded();

/// The program (not the Python module) may start itself again when it first loads the module:
/// with glibc's malloc set to advise transparent huge pages and not to trim (GLIBC_TUNABLES,
/// read only at start-up), unless GLIBC_TUNABLES already sets glibc.malloc.hugetlb or
/// NLRHEO_MALLOC_TUNING=0. A cold 1024^2 field2d solve then costs 2.0 instead of 3.4 µs a node
/// (docs/numerics.md#huge-pages). `argv` must stay valid. Forked children (a sweep's jobs)
/// never restart: they would run the parent's command.
void allow_restart_with_malloc_tuning(char** argv);

/// True when this process's malloc advises huge pages (GLIBC_TUNABLES has glibc.malloc.hugetlb=1).
bool malloc_huge_pages();

/// True when PETSc is not initialised and no MPI launcher started this process (no
/// OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK): the process is one rank, and a serial solve
/// need not load PETSc and MPI at all.
bool alone_and_uninitialized();

}  // namespace nlrheo::petsc_module

extern "C" const nlrheo::petsc_module::Table* nlrheo_petsc_module_table();
