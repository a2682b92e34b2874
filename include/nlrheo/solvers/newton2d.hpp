#pragma once
/// Newton's method on the 2D discrete law: PETSc SNES (newtonls, backtracking) on a 2D DMDA
/// (star stencil, width 1, periodic where the scene says), the analytic 5-point Jacobian,
/// GMRES with a scalable preconditioner (default: geometric MG on the DMDA, else BoomerAMG; see
/// benchmarks/RESULTS.md), and the
/// convergence test on max|R| of the scaled residual as in 1D. Distributed over the ranks of
/// PETSC_COMM_WORLD (or one rank: `on_world = false`), with the same results to tolerance.
///
/// The pseudo-time fallback (SUNDIALS CVODE, BDF + SPGMR preconditioned by the same PETSc
/// preconditioner on I - gamma dR/dt) marches ds/dt = rate R(s) on the same DMDA. CVODE sees
/// each rank's owned nodes as a serial vector whose reductions are MPI all-reduces.
#include <memory>
#include <string>
#include <vector>

#include "nlrheo/scene/scene2d.hpp"
#include "nlrheo/solvers/discretization2d.hpp"

namespace nlrheo {

/// The preconditioner `choice` becomes on this grid (auto -> mg or hypre; mg -> hypre where the
/// grid does not coarsen or no DMDA is attached).
Preconditioner resolve_preconditioner(const StressField2D& field, Preconditioner choice, bool with_dm = true);

/// Levels of geometric multigrid the grid allows (both directions halved together, each keeping
/// an even number of intervals >= 4); 1 when it does not coarsen.
int multigrid_levels(const StressField2D& field);

struct Newton2DResult {
  bool converged = false;
  std::string reason;
  int iterations = 0;
  int linear_iterations = 0;  ///< Krylov iterations summed over the Newton steps
  int residual_evaluations = 0;
  /// Steps on the last Jacobian and preconditioner, taken once max|R| met the tolerance
  /// (solver.certifying_step, docs/numerics.md#certifying-step); counted in `iterations`.
  int certifying_steps = 0;
  double residual_norm = 0;     ///< max |R| at the end
  std::vector<double> history;  ///< max |R| per iteration
};

struct PseudoTime2DResult {
  bool reached = false;
  double t = 0;
  long steps = 0;
  double rate_norm = 0;  ///< max |ds/dt| at the end
  std::string message;
};

class Newton2D {
 public:
  Newton2D(const Discretization2D& disc, const Solver2DOptions& options, bool on_world = true);
  ~Newton2D();
  Newton2D(const Newton2D&) = delete;
  Newton2D& operator=(const Newton2D&) = delete;

  /// True when this solver's objects serve `field` with `options` on the same communicator:
  /// the same nodes, periodicity and lengths (the DMDA, its coordinates and the multigrid
  /// levels depend on nothing else) and equal options (the KSP, SNES and PC were set from them).
  bool fits(const StressField2D& field, const Solver2DOptions& options, bool on_world) const;
  /// Solves `disc` from now on, keeping the DMDA, SNES, Jacobian and multigrid hierarchy (a
  /// sweep's next value, docs/sweeps.md#field2d). `disc` must be on this grid (std::logic_error
  /// otherwise) and outlive its use here.
  void rebind(const Discretization2D& disc);

  /// Solves from the full-grid guess `s` (index j * n_x + i, the same on every rank); on
  /// return `s` holds the full-grid result (last iterate on failure) on every rank.
  Newton2DResult solve(std::vector<double>& s);
  /// Pseudo-time march of `s` in place (full grid, every rank).
  PseudoTime2DResult march(std::vector<double>& s, double switch_tolerance, double t_max = 1e12,
                           long max_steps = 20000);

  /// Least-squares potential u of the edge-averaged gradient field (g_x, g_z) (full grid, every
  /// rank): minimises sum over grid edges of w_e (u_b - u_a - h_e g_e)^2, w_e = 1/h_e^2, a
  /// Poisson problem (CG + GAMG, constants removed; the operator and its set-up solver are kept
  /// for the next call, the grid being the same); u has zero mean. Returns the rms edge
  /// mismatch |du/dh - g_e| divided by the rms |g|.
  double integrate_gradient(const std::vector<double>& g_x, const std::vector<double>& g_z,
                            std::vector<double>& u);

  int ranks() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlrheo
