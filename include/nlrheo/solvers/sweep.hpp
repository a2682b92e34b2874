#pragma once
/// Parameter sweeps with continuation (issue 4).
///
/// Each value's scene comes from a caller-supplied builder (the CLI re-reads the scene with
/// `--set param=value`, so every value is validated like a scene of its own). Each step starts
/// from the previous solution (natural continuation). A step whose warm-started Newton fails is
/// retried through intermediate values (step halving, up to `max_halvings` levels), and only
/// then from the cold guess with the pseudo-time fallback. Where the status changes between
/// static and flowing, the threshold is located by bisection on the sign of the lowest
/// eigenvalue of the linearisation about I = 0 and reported as a row of its own.
///
/// Folds: for the geometries here the flowing branch is single-valued in every stress
/// parameter (U grows monotonically with the stress), so natural continuation with step
/// control suffices; no pseudo-arclength continuation is implemented.
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "nlrheo/scene/scene.hpp"

namespace nlrheo {

struct SweepRow {
  double value = 0;
  std::string status;  ///< "flowing", "static", "failed" or "transition"
  int newton_iterations = 0;
  int solves = 0;  ///< solves spent on this row (halvings included)
  bool used_pseudo_time = false;
  double ell_fit = kNaN(), ell_fit_err = kNaN(), gamma_dot_inf = kNaN(), gamma_dot_inf_err = kNaN();
  double fit_covariance = kNaN(), fit_correlation = kNaN();
  bool fit_degenerate = false;
  double ell_analytic = kNaN(), Y = kNaN();
  double I_center = kNaN(), I_edge = kNaN(), edge_nonlinearity = kNaN();
  double wall_velocity = kNaN(), tau = kNaN(), lambda_min = kNaN();
  /// Integral of the velocity over the grid (the incline's volume flux per unit width, d sqrt(g d));
  /// 0 when static; the last column of sweep.csv, after the columns of earlier versions.
  double flux = kNaN();
  std::string message;

  static constexpr double kNaN() { return std::numeric_limits<double>::quiet_NaN(); }
};

struct SweepResult {
  std::string param;
  std::vector<SweepRow> rows;
  /// Least-squares slope of ln(ell_fit) against ln|Y - 1| on each side of Y = 1, over the
  /// flowing rows with a fit (at least three); NaN when not available. Linear response gives
  /// -1/2 as Y -> 1 (above yield l_> also carries sqrt(Y), so a wide range above 1 is flatter).
  double exponent_below = SweepRow::kNaN(), exponent_above = SweepRow::kNaN();
  int exponent_points_below = 0, exponent_points_above = 0;
  int solves = 0;
  double seconds = 0;
  double analysis_seconds = 0;  ///< of `seconds`: the per-row analysis (fit_seconds of it the sinh fits)
  double fit_seconds = 0;
};

/// The per-row analysis: everything sweep.csv reports; all but the sinh fit (its columns
/// ell_fit .. fit_degenerate left blank: the fit costs about as much as a solve at n ~ 200,
/// the other columns almost nothing); or none (only the solve's own columns: benchmarks).
enum class SweepAnalysis { Full, NoFit, None };

struct SweepOptions {
  int max_halvings = 6;
  SweepAnalysis analysis = SweepAnalysis::Full;
  /// Each row's sinh fit starts from the previous row's ln(ell) instead of its own scan.
  /// false: every fit as in `nlrheo solve`, bit for bit. true: ~7 % less fit time, but the fit
  /// columns move by up to ~3e-8 relative (the paper cell, 301 rows: Levenberg-Marquardt's stall
  /// rule resolves the minimum to that from a different start; ell_fit_err/ell_fit is ~1e-3).
  bool warm_fit = false;
  /// Called after each row (progress display); may be empty.
  std::function<void(std::size_t done, std::size_t total, const SweepRow&)> progress;
};

using SceneBuilder = std::function<Scene(double value)>;

SweepResult run_sweep(const std::string& param, const std::vector<double>& values,
                      const SceneBuilder& scene_at, const SweepOptions& options = {});

/// The lowest eigenvalue of the linearisation about I = 0 when no wall imposes I > 0; NaN
/// otherwise (a wall with I > 0 always makes the cell flow).
double flow_threshold_eigenvalue(const Scene& scene);

/// sweep.csv: one row per value, blank fields where a quantity does not apply.
std::string sweep_csv(const SweepResult& r);

}  // namespace nlrheo
