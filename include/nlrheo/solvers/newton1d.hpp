#pragma once
/// Newton's method on the 1D discrete law with the analytic tridiagonal Jacobian. Two paths, one
/// answer (the choice is made in one place, `Newton1D::Impl::choose_backend`):
///
///  - PETSc SNES (newtonls, backtracking line search "bt") on a 1D DMDA, in the PETSc module opened
///    on first use (solvers/newton1d_snes.cpp, docs/architecture.md#petsc-module); on one rank the linear
///    solve is a Thomas PCSHELL, on several PCREDUNDANT. Used on more than one rank, when
///    PETSC_OPTIONS is set (so -snes_monitor, -snes_test_jacobian, -log_view ... keep working), or
///    when asked for (NewtonBackend::Petsc).
///  - Serial (default on one rank): the same iteration without PETSc (solvers/newton1d_serial.cpp):
///    newtonls with bt written out (line_search_bt.hpp), the same Thomas solve, the same
///    convergence rule (classify_convergence), and SNES's verdicts where SNES gives up (a failed
///    line search, a local minimum, a non-finite residual, a zero pivot, the evaluation budget).
///    It takes the iterates SNES takes, so a 1D solve on one rank never loads the PETSc module;
///    it also saves the DMDA/SNES set-up (~40 us) and PETSc's per-iteration overhead (~12 us).
///
/// The solver objects are built once and reused: warm-started sweeps pay only for residual and
/// Jacobian evaluations. Convergence is tested on the max-norm of the scaled residual
/// (attainable: its terms are O(1), so ~1e-15 is the round-off floor), with a step-size test as
/// the round-off safety net.
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "nlrheo/solvers/discretization1d.hpp"

namespace nlrheo {

enum class NewtonBackend {
  Automatic,  ///< serial on one rank without PETSC_OPTIONS, else PETSc SNES
  Petsc,      ///< always PETSc SNES
  Serial,     ///< the serial path even with PETSC_OPTIONS set; PETSc SNES on more than one rank
};

struct NewtonOptions {
  double tolerance = 1e-13;  ///< max |R_i| at convergence, relative to Discretization1D::residual_scale()
  int max_iterations = 50;
  bool verbose = false;  ///< print each iteration's residual on stderr
  NewtonBackend backend = NewtonBackend::Automatic;
};

struct NewtonResult {
  bool converged = false;
  std::string reason;  ///< PETSc's SNESConvergedReason, as text
  int iterations = 0;
  int residual_evaluations = 0;
  double residual_norm = 0;     ///< max |R_i| at the end
  std::vector<double> history;  ///< 2-norm of R per iteration (PETSc's history)
  /// "serial" or "petsc": the path that solved
  std::string backend;
};

class Newton1D {
 public:
  Newton1D(const Discretization1D& disc, NewtonOptions options);
  ~Newton1D();
  Newton1D(const Newton1D&) = delete;
  Newton1D& operator=(const Newton1D&) = delete;

  /// Points the solver at another discretisation of the same size (continuation: the grid, the
  /// SNES and the matrices stay; only the residual changes).
  void set_discretization(const Discretization1D& disc);

  /// Solves R(s) = 0 from the initial guess in `s` (overwritten by the result on success and
  /// left at the last iterate on failure).
  NewtonResult solve(std::span<double> s);

  /// Per-solve changes to the options (both paths apply them through the same convergence test).
  struct SolveControl {
    /// > 0: the solve also ends (converged) once a step was <= early_stop_step (2-norm) and
    /// max|R| <= early_stop_step^2 * residual_scale(): Newton is then in its quadratic regime,
    /// and the error is about the next step. For a first solve that later Newton steps continue
    /// (compact6's correction passes).
    double early_stop_step = 0;
  };
  NewtonResult solve(std::span<double> s, SolveControl control);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlrheo
