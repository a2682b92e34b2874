#include "convergence.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nlrheo {

const char* reason_name(ConvergedReason r) {
  switch (r) {
    case ConvergedReason::Iterating: return "CONVERGED_ITERATING";
    case ConvergedReason::FnormAbs: return "CONVERGED_FNORM_ABS";
    case ConvergedReason::SnormRelative: return "CONVERGED_SNORM_RELATIVE";
    case ConvergedReason::FunctionDomain: return "DIVERGED_FUNCTION_DOMAIN";
    case ConvergedReason::FunctionCount: return "DIVERGED_FUNCTION_COUNT";
    case ConvergedReason::LinearSolve: return "DIVERGED_LINEAR_SOLVE";
    case ConvergedReason::FnormNan: return "DIVERGED_FNORM_NAN";
    case ConvergedReason::MaxIterations: return "DIVERGED_MAX_IT";
    case ConvergedReason::LineSearch: return "DIVERGED_LINE_SEARCH";
    case ConvergedReason::LocalMin: return "DIVERGED_LOCAL_MIN";
  }
  return "?";
}

ConvergedReason classify_convergence(const ConvergenceInput& in) {
  const double floor = 16 * std::numeric_limits<double>::epsilon() * in.s_inf;
  if (!std::isfinite(in.residual_2)) return ConvergedReason::FnormNan;
  // A small residual alone does not bound the error: R = J ds, and ||J^-1|| reaches 1e7..1e9 on
  // n = 1e5 points, so |R| = 1e-13 can leave s 1e-6 off (measured: a warm start one Newton step
  // from Y_b + 4e-4 gave U off by 1.7e-6 at nu = 1000). Newton's error after a step is ~ the
  // step squared, so the last step must also be small (max_final_step, 1e-6: error ~1e-12; a 2D
  // sequence's coarse grids ask less), and a warm start
  // is accepted without a step only at the round-off floor.
  const bool small_step = in.iteration > 0 && in.step_2 <= in.max_final_step;
  if (in.residual_inf <= std::max(in.tolerance * in.scale, floor) && (small_step || in.residual_inf <= floor))
    return ConvergedReason::FnormAbs;
  if (in.iteration > 0 && in.step_2 <= 1e-14 * std::sqrt(in.unknowns) && in.residual_inf <= 1e-9 * in.scale)
    return ConvergedReason::SnormRelative;
  if (in.iteration >= in.max_iterations) return ConvergedReason::MaxIterations;
  return ConvergedReason::Iterating;
}

}  // namespace nlrheo
