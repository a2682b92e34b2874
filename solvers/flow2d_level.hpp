#pragma once
// One grid level of the coupled solve (flow2d_level.cpp): Newton on PETSc SNES, pseudo-transient
// continuation when Newton needs a basin, the linear solve solver.linear asks for. Private to
// the solvers layer; the grid sequence around it is flow2d_newton.cpp (docs/numerics.md#coupled-flows).
#include <vector>

#include <petscsys.h>  // MPI_Comm, without OpenMPI's C++ bindings

#include "nlrheo/solvers/flow2d.hpp"

namespace nlrheo::flow2d {

/// What one level's solve gives: Newton from the guess; when it fails, pseudo-transient
/// continuation from the same guess, then Newton again.
struct LevelOutcome {
  bool converged = false;
  bool pseudo_time = false;
  int newton = 0, pseudo_time_steps = 0, residual_evaluations = 0;
  int preconditioner_builds = 0;  ///< iterative solve: set-ups of the kept preconditioner
  double residual = 0;
  std::vector<double> x;
  FlowSolution::Worst worst;  ///< where the level's largest residual sits
  const char* linear = "lu";  ///< the Newton steps' linear solve: lu, iterative, iterative->lu
};

/// Solves `scene`'s grid from `guess` (collective over `comm`); `max_pseudo_steps` 0: Newton only
/// (a warm start, whose failure goes to the full solve).
LevelOutcome solve_flow_level(const FlowScene& scene, std::vector<double> guess, MPI_Comm comm,
                              int max_pseudo_steps);

}  // namespace nlrheo::flow2d
