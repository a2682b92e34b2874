#pragma once
/// The coupled anti-plane solve (scene/flow2d.hpp for the equations and keys; docs/numerics.md
/// #coupled-flows for the method):
///
///   Grid sequencing (coarse to fine, each level's guess the interpolated solution below it) of
///   Newton (PETSc SNES, line search, on a DMDA with 3 unknowns per cell for the gradient law, v,
///   ln I, ln mu, and 2 for NGF, v, ln g) with the exact Jacobian (forward-mode dual numbers over the 5-cell stencil) and a
///   direct sparse solve (MUMPS) of each Newton system, from a built-in guess. When Newton does not
///   converge from it: pseudo-transient continuation (the momentum and non-local rows relax in a
///   pseudo-time whose step grows as the residual falls), then Newton again.
///
/// Everything is collective over PETSC_COMM_WORLD (`on_world = false`: this rank alone); the
/// solution is gathered on every rank.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/flow2d.hpp"

namespace nlrheo {

struct FlowSolution {
  const FlowScene* scene = nullptr;
  std::vector<double> unknowns;  ///< per cell: dof() values (index (j n_x + i) dof + field)
  // Per cell, from the unknowns:
  std::vector<double> v;          ///< omega (split bottom) or u (channel)
  std::vector<double> I, mu, g;   ///< g: NGF's fluidity (empty for the gradient law)
  std::vector<double> gamma_dot;  ///< |gamma_dot|
  bool converged = false;
  /// "newton", "pseudo_time+newton" (when a level needed it), "continuation", "ngf+..." or
  /// "slope_continuation from theta = X" (docs/outputs.md)
  std::string method;
  struct Level {
    int n_x, n_z, newton_iterations, pseudo_time_steps;
    bool converged;
    double seconds;                 ///< wall time of the level's solve
    std::string linear = "lu";      ///< the Newton steps' linear solve: lu, iterative, iterative->lu
    int preconditioner_builds = 0;  ///< iterative solve: how often its kept preconditioner was built
  };
  std::vector<Level> levels;  ///< grid sequencing, coarsest first
  std::string message;
  int newton_iterations = 0, pseudo_time_steps = 0, residual_evaluations = 0;
  double residual_norm = 0;  ///< max |R| at the end
  /// Where the finest grid's largest residual sits: its row ("momentum", "kinematic",
  /// "non-local" or "fluidity") and cell centre (diagnostics of a failed solve).
  struct Worst {
    std::string row;
    double x = 0, z = 0, value = 0;
    /// Gradient law: cells where 1 - nu Laplacian(I)/I < 0 (the law would need mu < 0), and
    /// the most negative one's centre.
    int negative_law_cells = 0;
    double negative_x = 0, negative_z = 0;
  } worst;
  int ranks = 1;
  double seconds = 0;
};

/// Solves the scene (collective). `start`: the unknowns of a solution on the same grid (the
/// previous value of a sweep, docs/sweeps.md#coupled-flows): Newton on the fine grid from it
/// first, without pseudo-time; only when that fails the solve from the built-in guess as without.
FlowSolution solve_flow2d(const FlowScene& scene, bool on_world = true,
                          const std::vector<double>* start = nullptr);

/// The built-in initial guess (per cell, dof() values): an error-function band from the split
/// point to the surface, or Bagnold's profile damped toward no-slip sidewalls.
std::vector<double> flow2d_initial_guess(const FlowScene& scene);

/// The unknowns `coarse_unknowns` of `coarse` interpolated onto the grid of `fine` (the same
/// scene on another grid): the next level's guess in grid sequencing.
std::vector<double> flow2d_prolong(const FlowScene& coarse, const std::vector<double>& coarse_unknowns,
                                   const FlowScene& fine);

/// The discrete residual of `unknowns` (every row; tests and diagnostics).
std::vector<double> flow2d_residual(const FlowScene& scene, const std::vector<double>& unknowns);
/// The row and cell of the largest residual of `unknowns`, and where the gradient law asks for a
/// negative stress ratio (a failed solve's diagnostics).
FlowSolution::Worst flow2d_worst_residual(const FlowScene& scene, const std::vector<double>& unknowns);
/// Its exact Jacobian as a dense row-major matrix (small grids only: tests of the Jacobian).
std::vector<double> flow2d_jacobian(const FlowScene& scene, const std::vector<double>& unknowns);

/// Wall loads from the solution's own face stresses (the discrete balance is conservative, so
/// they balance to the solver's tolerance).
struct FlowBalance {
  // split bottom: torques 2 pi sum r^2 tau . n on the walls, on the material
  double driven = 0, resisting = 0;
  // channel (whole width, per unit length down the slope): forces on the material
  double driving = 0, base = 0, sidewalls = 0;
  double balance_error = 0;  ///< (driving - resisting) / driving
};
FlowBalance flow2d_balance(const FlowSolution& sol);

/// The surface profile and its error-function fit omega/Omega = (1 - erf((r - r_c)/W))/2.
struct ShearZone {
  double r_c = 0, W = 0, r_c_error = 0, W_error = 0;
  bool fitted = false;
  std::string message;
};
ShearZone fit_shear_zone(const FlowSolution& sol);

/// Columns r|y, z, omega|u, I, mu, P [, g]; one row per cell, x fastest.
io::CsvTable flow2d_field_table(const FlowSolution& sol);
/// r, omega_over_Omega (split bottom) or y, u (channel), along the surface row of cells.
io::CsvTable flow2d_surface_table(const FlowSolution& sol);
/// VTK XML RectilinearGrid of the cell centres with the fields of field.csv.
std::string flow2d_vtr(const FlowSolution& sol);
/// status, solver diagnostics, shear_zone and torque, or flux, u_surface_centre and force; the
/// resolved scene, version and git revision.
nlohmann::json flow2d_summary(const FlowSolution& sol, const nlohmann::json& resolved);

}  // namespace nlrheo
