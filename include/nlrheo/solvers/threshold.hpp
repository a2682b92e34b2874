#pragma once
/// Flow threshold with dI/dn = 0 at both walls (stress control).
///
/// I = 0 is always a solution. Linearising nu I'' = I (1 - mu_a/mu(I)) about I = 0 (where
/// mu -> mu_c) gives the operator A psi = -nu psi'' + (1 - Y(z)) psi with Neumann ends; a
/// flowing solution branches off only when its lowest eigenvalue is negative (PHYSICS.md).
/// Discretised with second-order differences and mirror ghosts, A is similar to a symmetric
/// tridiagonal pencil (S, W), W = diag(1/2, 1, ..., 1, 1/2), so Sylvester's law of inertia
/// (the signs of the LDL^T pivots of S - lambda W) counts eigenvalues below lambda in O(n);
/// bisection then gives lambda_min to round-off.
#include <span>

namespace nlrheo {

/// Number of eigenvalues of A below lambda.
std::size_t count_eigenvalues_below(std::span<const double> Y, double nu, double h, double lambda);

/// Lowest eigenvalue of A (units of the law's 1 - Y: dimensionless). Lies in [min(1-Y), max(1-Y)].
double lowest_eigenvalue_neumann(std::span<const double> Y, double nu, double h);

}  // namespace nlrheo
