#pragma once
/// The one tridiagonal solver of the 1D layer (the Newton steps of newton1d.cpp, the compact6
/// correction and the velocity-control derivative of solve1d.cpp), so every path takes
/// bit-identical steps on the same Jacobian.
#include <vector>

#include "nlrheo/solvers/discretization1d.hpp"

namespace nlrheo {

/// Solves T x = b by the Thomas algorithm: no pivoting, like PETSc's LU (the Jacobian's rows
/// are diagonally dominant, or identity rows at walls). `x` may be `b` (solve in place);
/// `scratch` holds n values. Returns false on a zero or non-finite pivot, a numerical failure
/// the caller must report: `x` then holds no solution.
[[nodiscard]] bool solve_tridiagonal(const Tridiagonal& T, const double* b, double* x, double* scratch);

/// In place: `b` becomes the solution (scratch allocated here). False as above.
[[nodiscard]] bool solve_tridiagonal(const Tridiagonal& T, std::vector<double>& b);

}  // namespace nlrheo
