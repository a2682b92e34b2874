#pragma once
// The backtracking line search of the 1D serial Newton path (newton1d.cpp), written to behave as
// PETSc's SNESLINESEARCHBT does inside SNESNEWTONLS with the settings Newton1D gives SNES
// (petsc_support.cpp: no objective, stol = 0, bt's defaults), so that the serial path takes the
// same iterates as the SNES path (docs/numerics.md#line-search). Private to the solvers layer;
// no PETSc here.
#include <cmath>
#include <optional>

namespace nlrheo {

/// bt's defaults in PETSc (3.18): sufficient-decrease parameter, smallest step length, and the
/// number of cubic backtracks after the quadratic one.
struct BacktrackSettings {
  double alpha = 1e-4;
  double min_lambda = 1e-12;
  int max_backtracks = 40;
};

enum class BacktrackOutcome {
  Accepted,        ///< the last trial point is the new iterate (its step length in `lambda`)
  NoReduction,     ///< no sufficient decrease above min_lambda: SNES's line-search failure
  NonFiniteTrial,  ///< a backtracked trial point's residual was not finite: also a failure
  NonFiniteFull,   ///< not finite even at min_lambda while halving the full step: SNES diverges
  OutOfResiduals   ///< the residual budget was spent (SNES_DIVERGED_FUNCTION_COUNT)
};

struct BacktrackResult {
  BacktrackOutcome outcome;
  double lambda;
};

/// Searches x - lambda y for lambda in (0, 1] on the merit 0.5 |R|^2. `f` is |R(x)|^2 and `slope`
/// the initial slope (R, J y), made negative by the caller as bt does. `trial(lambda)` evaluates
/// the residual at x - lambda y and returns |R|^2 there (non-finite when R is), or nullopt when
/// the residual budget is spent; the point of the last call is the accepted one.
///
/// The rules (bt's, Dennis & Schnabel's backtracking): while the full step's residual is not
/// finite, halve lambda (down to min_lambda); accept when 0.5 g <= 0.5 f + alpha lambda slope;
/// else one quadratic fit through f, slope and g, then cubic fits through the last two trials,
/// each new lambda kept within [0.1, 0.5] of the previous one, strict decrease asked from there
/// on; below min_lambda it fails. After max_backtracks cubic fits bt keeps the last trial.
template <class Trial>
BacktrackResult backtrack(double f, double slope, const BacktrackSettings& set, Trial&& trial) {
  // The next lambda within [0.1, 0.5] of the last. Written as bt's comparisons so that a NaN
  // fit gives a NaN lambda (the trial is then not finite), as it does in PETSc.
  const auto safeguard = [](double fit, double lambda) {
    if (fit > 0.5 * lambda) fit = 0.5 * lambda;
    return fit <= 0.1 * lambda ? 0.1 * lambda : fit;
  };
  double lambda = 1;  // bt's damping
  double g = 0;
  for (;;) {
    const std::optional<double> t = trial(lambda);
    if (!t) return {BacktrackOutcome::OutOfResiduals, lambda};
    g = *t;
    if (std::isfinite(g)) break;
    if (lambda <= set.min_lambda) return {BacktrackOutcome::NonFiniteFull, lambda};
    lambda *= 0.5;
  }
  if (0.5 * g <= 0.5 * f + lambda * set.alpha * slope) return {BacktrackOutcome::Accepted, lambda};
  // (bt's exit for a tiny full step, stol |x| > |y|, never applies: stol = 0.)

  // Quadratic fit of the merit along the step: m(0) = f/2, m'(0) = slope, m(lambda) = g/2.
  double prev_lambda = lambda, prev_g = g;
  lambda = safeguard(-slope / (g - f - 2 * lambda * slope), lambda);
  {
    const std::optional<double> t = trial(lambda);
    if (!t) return {BacktrackOutcome::OutOfResiduals, lambda};
    g = *t;
  }
  if (!std::isfinite(g)) return {BacktrackOutcome::NonFiniteTrial, lambda};
  if (0.5 * g < 0.5 * f + lambda * set.alpha * slope) return {BacktrackOutcome::Accepted, lambda};

  // Cubic fits m(l) = a l^3 + b l^2 + slope l + f/2 through the last two trials.
  for (int k = 0; k < set.max_backtracks; ++k) {
    if (lambda <= set.min_lambda) return {BacktrackOutcome::NoReduction, lambda};
    const double r1 = 0.5 * (g - f) - lambda * slope;
    const double r2 = 0.5 * (prev_g - f) - prev_lambda * slope;
    const double l1 = lambda * lambda, l2 = prev_lambda * prev_lambda;
    const double a = (r1 / l1 - r2 / l2) / (lambda - prev_lambda);
    const double b = (-prev_lambda * r1 / l1 + lambda * r2 / l2) / (lambda - prev_lambda);
    double disc = b * b - 3 * a * slope;
    if (disc < 0) disc = 0;
    const double fit = a == 0 ? -slope / (2 * b) : (-b + std::sqrt(disc)) / (3 * a);
    prev_lambda = lambda, prev_g = g;
    lambda = safeguard(fit, lambda);
    const std::optional<double> t = trial(lambda);
    if (!t) return {BacktrackOutcome::OutOfResiduals, lambda};
    g = *t;
    if (!std::isfinite(g)) return {BacktrackOutcome::NonFiniteTrial, lambda};
    if (0.5 * g < 0.5 * f + lambda * set.alpha * slope) return {BacktrackOutcome::Accepted, lambda};
  }
  return {BacktrackOutcome::Accepted, lambda};
}

}  // namespace nlrheo
