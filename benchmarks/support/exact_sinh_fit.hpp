#pragma once
// The paper's sinh fit of a bulk velocity profile solved to machine precision, independent of
// the product's Levenberg-Marquardt (calibration::fit_sinh_profile), as the accuracy study's
// yardstick for the fitted length.
#include <vector>

namespace nlrheo::bench {

// Least squares of u(z) = u_c + gd ell sinh(z/ell) ... on |z| <= H/2 (the form of
// calibration/profile_fit.hpp), minimised over ell to the last bit: gd is eliminated in closed
// form at fixed c = H/(2 ell), chi2(c) = yy - xy^2/xx, and d chi2/dc = 0 is bracketed by a log
// scan and bisected. z = +-H/2 must be nodes (they are on every grid of the accuracy ladder).
// Returns ell.
double exact_sinh_ell(const std::vector<double>& z, const std::vector<double>& u, double H);

}  // namespace nlrheo::bench
