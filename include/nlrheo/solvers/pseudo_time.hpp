#pragma once
/// Pseudo-transient continuation: march ds/dt = (nu/h^2) R(s) with SUNDIALS CVODE (BDF,
/// banded direct solve with the analytic tridiagonal Jacobian) until the flow has nearly
/// stopped, so a poor initial guess lands in Newton's basin.
///
/// ds/dt = nu (s'' + s'^2) - g is the parabolic relaxation dI/dt = nu I'' - I g written for
/// s = ln I: it is stable, decays to the steady law, and is what an unsteady flow would do.
#include <span>
#include <string>

#include "nlrheo/solvers/discretization1d.hpp"

namespace nlrheo {

struct PseudoTimeOptions {
  double switch_tolerance = 1e-5;  ///< stop when max |ds/dt| <= this (physical units)
  double t_max = 1e12;             ///< pseudo-time cap (time unit d sqrt(rho/P))
  long max_steps = 200000;         ///< bounded work
  bool verbose = false;
};

struct PseudoTimeResult {
  bool reached = false;  ///< switch tolerance reached
  double t = 0;
  long steps = 0;
  double rate_norm = 0;  ///< max |ds/dt| at the end
  std::string message;
};

/// Marches `s` in place.
PseudoTimeResult pseudo_time_march(const Discretization1D& disc, std::span<double> s,
                                   const PseudoTimeOptions& opt);

}  // namespace nlrheo
