#pragma once
/// Flow threshold when no wall imposes I > 0 (every wall "neumann" or a no-flow wall I = 0).
///
/// I = 0 is then always a solution. Linearising nu Laplacian(I) = I (1 - mu_a/mu(I)) about
/// I = 0 (where mu -> mu_c) gives the operator A psi = -nu Laplacian(psi) + (1 - Y) psi; a
/// flowing solution branches off only when its lowest eigenvalue is negative (docs/physics.md#static-solution, #incline-threshold; on
/// an incline with I = 0 at the base and dI/dz = 0 at the surface this is h > h_stop =
/// (pi/2) sqrt(nu/(Y - 1))). Discretised with second-order differences (mirror ghosts at
/// Neumann ends, no-flow ends removed, conservative polar form when r is given), A is similar
/// to a symmetric tridiagonal pencil (S, W), so Sylvester's law of inertia (the signs of the
/// LDL^T pivots of S - lambda W) counts eigenvalues below lambda in O(n); bisection then gives
/// lambda_min to round-off.
#include <span>

#include "nlrheo/scene/scene.hpp"

namespace nlrheo {

enum class ThresholdEnd { Neumann, NoFlow };

struct ThresholdProblem {
  std::span<const double> Y;  ///< Y at the grid points
  double nu = 0, h = 0;
  std::span<const double> r;  ///< radii (polar); empty when planar
  ThresholdEnd bottom = ThresholdEnd::Neumann, top = ThresholdEnd::Neumann;
};

/// Number of eigenvalues of A below lambda.
std::size_t count_eigenvalues_below(const ThresholdProblem& p, double lambda);

/// Lowest eigenvalue of A (dimensionless, as 1 - Y). For Neumann ends it lies in
/// [min(1 - Y), max(1 - Y)]; no-flow ends raise it.
double lowest_eigenvalue(const ThresholdProblem& p);

/// True when the wall imposes flow, so the scene has no threshold: a local wall, or a Dirichlet
/// wall with I > 0 (the gradient law) or g > 0 (NGF, whose walls set the fluidity).
bool wall_imposes_flow(const BoundaryCondition& bc, const Rheology& rheology);
/// Either wall of `scene` imposes flow.
bool walls_impose_flow(const Scene& scene);

/// The problem of a scene whose walls impose no flow: its field's Y, h and r, the scene's nu,
/// and each wall Neumann or no-flow. It views `field`, which must outlive it.
ThresholdProblem threshold_problem(const StressField1D& field, const Scene& scene);

}  // namespace nlrheo
