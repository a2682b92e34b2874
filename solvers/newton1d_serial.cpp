// The serial path of Newton1D (newton1d.hpp): PETSc's SNESNEWTONLS with the bt line search as the
// SNES path runs it (newton1d_snes.cpp, petsc_support.cpp's settings), iteration for iteration,
// without PETSc: the same residual, Jacobian, Thomas solve and convergence rule, the same line
// search (line_search_bt.hpp) and the same verdicts where SNES gives up. So a 1D solve on one
// rank never loads the PETSc module (docs/numerics.md#newton, docs/architecture.md#petsc-module).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "line_search_bt.hpp"
#include "newton1d_impl.hpp"

namespace nlrheo {

namespace {

// Sum of squares and max |.| in one pass (the sum in index order). A NaN entry makes the sum
// NaN (std::max skips it in `inf`), an infinite one both infinite.
struct Norms {
  double sq = 0, inf = 0;
  // A residual entry that is not finite: SNES's domain error (newton1d_snes.cpp's callback).
  bool not_finite() const { return !std::isfinite(inf) || std::isnan(sq); }
};
Norms norms(const std::vector<double>& v) {
  Norms r;
  for (double x : v) r.sq += x * x, r.inf = std::max(r.inf, std::fabs(x));
  return r;
}

// The 2-norm as PETSc's VecNorm (BLAS nrm2) gives it, also where the plain sum of squares would
// overflow or underflow (then summed again, scaled by the largest entry): a residual of 1e160 has
// a finite norm in SNES, and so here.
double norm2(const Norms& nm, const std::vector<double>& v) {
  if ((nm.sq >= 1e-290 && nm.sq <= 1e290) || nm.inf == 0 || !std::isfinite(nm.inf)) return std::sqrt(nm.sq);
  double sum = 0;
  for (double x : v) sum += (x / nm.inf) * (x / nm.inf);
  return nm.inf * std::sqrt(sum);
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

constexpr double kMaxStep = 1e8;  // bt's maxstep (PETSc's default): longer steps are scaled to it

}  // namespace

// After a failed line search (SNES allows one failure, maxFailures = 1) newtonls tests for a
// local minimum of |R|^2: ||J^T R|| / ||R|| < 1e-4 with the Jacobian of this iteration.
ConvergedReason Newton1D::Impl::line_search_failure(double fnorm) const {
  const std::size_t n = sR.size();
  double sq = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double v = tri.diag[i] * sR[i];
    if (i > 0) v += tri.upper[i - 1] * sR[i - 1];
    if (i + 1 < n) v += tri.lower[i + 1] * sR[i + 1];
    sq += v * v;
  }
  return std::sqrt(sq) / fnorm < 1e-4 ? ConvergedReason::LocalMin : ConvergedReason::LineSearch;
}

// newtonls as PETSc runs it: R(x0), the test at iteration 0; per iteration J(x), y = J^-1 R
// (Thomas), the bt line search along -y, x = the accepted point, the test. Where SNES stops
// early, this stops with SNES's verdict, `s` left at the last accepted iterate as SNES leaves it.
NewtonResult Newton1D::Impl::solve_serial(std::span<double> s) {
  const std::size_t n = disc->size();
  NewtonResult r;
  r.backend = "serial";
  sx.assign(s.begin(), s.end());
  sR.resize(n), sy.resize(n), sw.resize(n), sG.resize(n);
  evaluations = 0;
  disc->residual(sx.data(), sR.data(), 0, n);
  ++evaluations;
  const Norms r0 = norms(sR);
  double fnorm = r0.not_finite() ? r0.sq : norm2(r0, sR);
  ConvergedReason reason = ConvergedReason::Iterating;
  int it = 0;
  if (!std::isfinite(fnorm)) {
    // SNES stops before its first test (no history entry): a domain error or a NaN norm.
    reason = r0.not_finite() ? ConvergedReason::FunctionDomain : ConvergedReason::FnormNan;
    last_inf = r0.inf;
  } else {
    r.history.push_back(fnorm);
    reason = verdict(0, r0.inf, fnorm, 0, max_abs(sx));
  }

  // The last trial point's norms (the accepted one when the line search succeeds).
  Norms g;
  double g_norm = 0, w_inf = 0;
  bool full_step_ready = false;  // sw already holds x - y (lambda = 1)
  const BacktrackSettings settings;
  auto trial = [&](double lambda) -> std::optional<double> {
    if (evaluations >= petsc_module::kNewton1DMaxResiduals) return std::nullopt;
    if (!(lambda == 1 && full_step_ready)) {
      w_inf = 0;
      for (std::size_t i = 0; i < n; ++i) {
        sw[i] = sx[i] - lambda * sy[i];
        w_inf = std::max(w_inf, std::fabs(sw[i]));
      }
    }
    full_step_ready = false;
    disc->residual(sw.data(), sG.data(), 0, n);
    ++evaluations;
    g = norms(sG);
    // SNES sets a residual with a non-finite entry to +inf (SNESComputeFunction's domain error).
    g_norm = g.not_finite() ? std::numeric_limits<double>::infinity() : norm2(g, sG);
    return g_norm * g_norm;
  };

  while (reason == ConvergedReason::Iterating) {
    disc->jacobian(sx.data(), tri, 0, n);
    if (!nlrheo::solve_tridiagonal(tri, sR.data(), sy.data(), thomas_c.data())) {
      reason = ConvergedReason::LinearSolve;  // a zero pivot: PCSHELL's failure, KSP's, SNES's
      break;
    }
    // One pass: |y|, the initial slope (R, J y), the full-step point w = x - y, |w|_inf.
    double ysq = 0, slope = 0;
    w_inf = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double y = sy[i];
      double jy = tri.diag[i] * y;
      if (i > 0) jy = tri.lower[i] * sy[i - 1] + jy;
      if (i + 1 < n) jy += tri.upper[i] * sy[i + 1];
      ysq += y * y;
      slope += sR[i] * jy;
      sw[i] = sx[i] - y;
      w_inf = std::max(w_inf, std::fabs(sw[i]));
    }
    double ynorm = std::sqrt(ysq);
    full_step_ready = true;
    if (ynorm == 0) {  // bt fails at once on a zero step
      reason = line_search_failure(fnorm);
      break;
    }
    if (ynorm > kMaxStep) {  // bt scales the step down first, and takes the slope along it
      const double scale = kMaxStep / ynorm;
      for (double& y : sy) y *= scale;
      slope = 0;
      for (std::size_t i = 0; i < n; ++i) {
        double jy = tri.diag[i] * sy[i];
        if (i > 0) jy = tri.lower[i] * sy[i - 1] + jy;
        if (i + 1 < n) jy += tri.upper[i] * sy[i + 1];
        slope += sR[i] * jy;
      }
      ynorm = kMaxStep;
      full_step_ready = false;
    }
    if (slope > 0) slope = -slope;  // bt's guard: the step is taken as a descent direction
    if (slope == 0) slope = -1;

    const BacktrackResult ls = backtrack(fnorm * fnorm, slope, settings, trial);
    if (ls.outcome == BacktrackOutcome::OutOfResiduals) {
      reason = ConvergedReason::FunctionCount;
      break;
    }
    if (ls.outcome == BacktrackOutcome::NonFiniteFull) {
      // (SNESCheckFunctionNorm: a domain error at the last trial, else a NaN norm)
      reason = g.not_finite() ? ConvergedReason::FunctionDomain : ConvergedReason::FnormNan;
      break;
    }
    if (ls.outcome != BacktrackOutcome::Accepted) {
      reason = line_search_failure(fnorm);
      break;
    }
    std::swap(sx, sw);
    std::swap(sR, sG);
    fnorm = g_norm;
    ++it;
    r.history.push_back(fnorm);
    // As SNES: the step's norm given to the test is the full (possibly scaled) step's, not lambda's.
    reason = verdict(it, g.inf, fnorm, ynorm, w_inf);
  }
  r.converged = static_cast<int>(reason) > 0;
  r.reason = reason_name(reason);
  r.iterations = it;
  r.residual_evaluations = evaluations;
  r.residual_norm = last_inf;
  std::copy(sx.begin(), sx.end(), s.begin());
  return r;
}

}  // namespace nlrheo
