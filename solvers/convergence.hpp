#pragma once
// The one convergence rule of the 1D and 2D Newton solvers, without PETSc: the 1D serial path
// (no PETSc loaded, docs/architecture.md#petsc-module) and both SNES paths (petsc_support.hpp)
// decide with it. Private to the solvers layer.

namespace nlrheo {

/// The verdicts the rule gives, numbered as PETSc's SNESConvergedReason (petsc_support.cpp
/// checks the numbers at compile time), so SNES takes them as they are; the rule itself gives
/// only the first five. The others are the verdicts SNES reaches on its own, which the 1D serial
/// path (newton1d.cpp) gives in the same cases.
enum class ConvergedReason : int {
  Iterating = 0,
  FnormAbs = 2,         ///< SNES_CONVERGED_FNORM_ABS
  SnormRelative = 4,    ///< SNES_CONVERGED_SNORM_RELATIVE
  FunctionDomain = -1,  ///< SNES_DIVERGED_FUNCTION_DOMAIN (a non-finite residual; serial path only)
  FunctionCount = -2,   ///< SNES_DIVERGED_FUNCTION_COUNT (serial path only)
  LinearSolve = -3,     ///< SNES_DIVERGED_LINEAR_SOLVE (a zero pivot; serial path only)
  FnormNan = -4,        ///< SNES_DIVERGED_FNORM_NAN
  MaxIterations = -5,   ///< SNES_DIVERGED_MAX_IT
  LineSearch = -6,      ///< SNES_DIVERGED_LINE_SEARCH (serial path only)
  LocalMin = -8         ///< SNES_DIVERGED_LOCAL_MIN (serial path only)
};

/// PETSc's name of the verdict (its SNESConvergedReasons[] text, e.g. "CONVERGED_FNORM_ABS").
const char* reason_name(ConvergedReason r);

/// For residuals in s = ln I.
struct ConvergenceInput {
  int iteration;
  double residual_inf;  ///< max |R_i|
  double residual_2;    ///< ||R||_2 (non-finite: diverged)
  double step_2;        ///< ||last Newton step||_2
  double s_inf;         ///< max |s_i|
  double unknowns;      ///< number of unknowns
  double tolerance;     ///< the user's tolerance on max |R_i|, relative to `scale`
  double scale;         ///< size of R's largest terms, max(1, h^2/nu)
  int max_iterations;
  double max_final_step = 1e-6;  ///< the last step's bound (2-norm) for convergence, see below
};
/// Converged when max|R| <= max(tolerance * scale, 16 eps max|s|) — attainable: the differences
/// s_{i+1} - s_i carry the rounding of s itself (a creep over 3000 e-folds floors at ~3e-13) —
/// together with a last Newton step <= max_final_step, 1e-6 (the error is then ~ its square; a
/// coarse grid of a 2D sequence asks less, docs/numerics.md#grid-sequencing), or, at the
/// round-off floor, when the step vanishes at a residual below 1e-9 * scale. At iteration 0 (a
/// warm start) only the round-off floor counts.
ConvergedReason classify_convergence(const ConvergenceInput& in);

}  // namespace nlrheo
