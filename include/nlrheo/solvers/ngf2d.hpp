#pragma once
/// The 2D solve of a field2d scene under NGF (rheology.model = "ngf"; docs/physics.md#ngf).
///
/// The fluidity equation xi^2 Laplacian(g) = g - g_loc, multiplied by |mu - mu_s|/A^2, is
/// linear in g for the given field: the gradient model's 5-point stencil (discretization2d.hpp,
/// same row scaling, mirror ghosts at Neumann sides, periodic wrap) is assembled once and
/// solved by one sparse LU factorisation (Eigen), no Newton iteration. An x-independent field
/// therefore gives the 1D second-order solution (ngf1d.hpp) to round-off.
///
/// Fixed sides keep field2d's keys: "local" is g = g_loc of the side's stress, "dirichlet" gives
/// the side's inertial number I (expression, > 0), imposed as the same shear rate,
/// g = I sqrt(P)/mu. The flow threshold (no fixed side) is not tested in 2D: a field with
/// mu > mu_s somewhere returns the flowing solution of the linear equation.
///
/// The LU runs on every rank on the full grid (the results are the same everywhere), so an
/// MPI run gives the serial answer; the anti-plane velocity is the gradient model's
/// collective Poisson solve.
#include "nlrheo/solvers/solve2d.hpp"

namespace nlrheo {

/// Solves `scene` (scene.rheology.is_ngf()). `on_world` as in solve_scene2d.
Solution2D solve_ngf_scene2d(const Scene2D& scene, bool on_world = true);

}  // namespace nlrheo
