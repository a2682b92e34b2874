#pragma once
/// Newton's method on the 1D discrete law: PETSc SNES (newtonls, backtracking line search) on
/// a 1D DMDA with the analytic tridiagonal Jacobian and a direct (LU, natural ordering) solve.
///
/// The SNES, DMDA and matrices are built once and reused: warm-started sweeps pay only for
/// residual and Jacobian evaluations. Convergence is tested on the max-norm of the scaled
/// residual (attainable: its terms are O(1), so ~1e-15 is the round-off floor), with a
/// step-size test as the round-off safety net.
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "nlrheo/solvers/discretization1d.hpp"

namespace nlrheo {

struct NewtonOptions {
  double tolerance = 1e-13;  ///< max |R_i| at convergence, relative to Discretization1D::residual_scale()
  int max_iterations = 50;
  bool verbose = false;      ///< print each iteration's residual on stderr
};

struct NewtonResult {
  bool converged = false;
  std::string reason;              ///< PETSc's SNESConvergedReason, as text
  int iterations = 0;
  int residual_evaluations = 0;
  double residual_norm = 0;        ///< max |R_i| at the end
  std::vector<double> history;     ///< 2-norm of R per iteration (PETSc's history)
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlrheo
