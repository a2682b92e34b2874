#pragma once
/// Steps 1-3 of issue 6: from shear-cell velocity profiles (profile_inputs.hpp) to mu(I) and the
/// linear estimate of nu (Bouzid et al., PRL 111, 238301, 2013). Step 4, the non-local fit of the
/// whole profiles, needs the solvers: include/nlrheo/estimators/calibration_run.hpp.
///
/// Per profile: mu = tau/P_b, the sinh fit of u on |z| <= H/2 (fit_sinh_profile),
/// I = |gd_inf| d / sqrt(P_b/rho) (error from gd_inf_err), Y_b = mu/mu_c once mu_c is known,
/// with >= 2 averaging blocks a block bootstrap of the fit (ell and gd_inf then carry the larger
/// of the fit's and the bootstrap's error),
/// and the linear-window measure of the bulk edge (linear_window_measure).
///
/// mu(I) = mu_c + b I^alpha on the above-yield points. Selection: start from the n_free + 1
/// points of highest mu (I > 0; more while their fit leaves mu_c with an infinite error), then
/// add the next point by mu while its mu exceeds the current fit's mu_c, refitting each time;
/// finally drop from the bottom points below the last mu_c.
/// Degenerate fits (l > H/2, or the fit failed) are excluded unless include_degenerate, except
/// a linear bulk (l > H/2, or l below the bin spacing), whose I is then the bulk slope's (flag
/// "linear_bulk");
/// |corr(gd, l)| > 0.99 is flagged "correlated" only (the errors already carry it).
/// Weighted when every selected point has an error (effective variance
/// sigma^2 = sigma_mu^2 + (dmu/dI sigma_I)^2, dmu/dI from the previous round), else unweighted.
///
/// nu from l(Y_b) on both sides (fit_nu), Y_b = mu/mu_c. Excluded by default: degenerate fits,
/// fits outside the linear regime (linear_window_measure > linear_window_max), failed fits and
/// Y_b within 1e-9 of 1. The error combines the fit's statistical error and the propagation of
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "nlrheo/calibration/block_errors.hpp"
#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/calibration/rheology_fit.hpp"

namespace nlrheo::calibration {

struct StepsOptions {
  std::optional<double> fixed_alpha;
  bool include_degenerate = false;  ///< also use degenerate / non-linear fits (flags stay)
  double linear_window_max = 0.1;   ///< linear_window_measure above this: "nonlinear"
  /// No profile usable for l(Y_b): nu_linear = NaN and a warning instead of an InputError (for
  /// callers with another estimator of nu, e.g. the non-local fit).
  bool allow_missing_nu = false;
  /// Every usable profile enters mu(I), with no selection by mu_c: for data that flow at every
  /// stress by construction (uniform shear at imposed wall velocities, no buffers), where a point
  /// near mu_c is a measurement of the law, not a creeping bulk below yield.
  bool all_flowing = false;
  /// mu(I) given, not fitted (calibrate --rheology, pipeline rheology_from): no profile is needed
  /// above yield and nu comes from as few as one profile.
  std::optional<PowerLaw> given_law;
  /// The given law's (mu_c, b, alpha) covariance when it is known (the pipeline's rheology_from:
  /// another group's mu(I) fit), propagated like a fitted law's; zero: unknown (--rheology).
  Eigen::Matrix3d given_law_covariance = Eigen::Matrix3d::Zero();
  std::string given_law_source = "--rheology";  ///< where the given law comes from, for messages
};

struct ProfileResult {
  std::string source;
  double tau = 0, P_b = 0, H = 0, Delta = 0;
  double mu = 0, mu_err = 0, I = 0, I_err = 0, Y_b = 0;
  SinhFit fit;
  std::string u_err_kind;  ///< ProfileData::u_err_kind of the input
  BootstrapFit bootstrap;  ///< block bootstrap of the sinh fit (resamples = 0: no blocks)
  /// Errors used downstream (mu(I) and l(Y_b) fits): the larger of the fit's and the bootstrap's.
  double ell_err = 0, gamma_dot_inf_err = 0;
  double linear_window = 0;  ///< linear_window_measure with the fitted law (+inf at Y_b = 1)
  bool degenerate = false;   ///< l > H/2, l below the data spacing ("unresolved") or no converged fit
  bool nonlinear = false;    ///< linear_window > linear_window_max
  bool in_mu_fit = false, in_nu_fit = false;
  /// l > H/2 or l below the bin spacing (the bulk is linear within its errors): I is the weighted
  /// bulk slope's, not gd_inf's (which the fixed-edge sinh form then does not pin); the point may
  /// enter mu(I), never nu.
  bool linear_bulk = false;
  bool no_buffer_forcing =
      false;  ///< ProfileData::no_buffer_forcing: a "nonlinear" rate is not biased by buffers
  /// "degenerate", "unresolved", "nonlinear", "fit_failed", "at_yield", "correlated", "linear_bulk",
  /// "gamma_dot_inf_below_yield" (Y_b < 1 and |gamma_dot_inf| > 3 sigma: a creep floor the theory forbids)
  std::vector<std::string> flags;
};

/// The paper's divergence check, l ~ |Y_b - 1|^p with p = -1/2 expected on each side: weighted
/// least squares of ln l = ln A + p ln|Y_b - 1| (sigma of ln l = ell_err/ell) over the points
/// usable for nu on that side; above yield of l sqrt(alpha/Y_b), since l_> = sqrt(nu Y/(alpha (Y-1)))
/// carries sqrt(Y). points < 2: not determined (NaN); points == 2: exact, no error.
struct DivergenceFit {
  std::size_t points = 0;
  double exponent = 0, exponent_err = 0, prefactor = 0, chi2 = 0;
};

struct StepsResult {
  std::vector<ProfileResult> profiles;
  MuFit mu_fit;
  NuFit nu_fit;
  ParamEstimate nu;  ///< nu_linear with the propagated error
  double nu_error_statistical = 0, nu_error_propagated = 0;
  /// The nu fit used the lengths' errors (its chi2 then measures their scatter; unweighted, the
  /// covariance is already scaled by chi2/dof).
  bool nu_weighted = false;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();  ///< (mu_c, b, alpha, nu)
  int selection_rounds = 0;
  DivergenceFit divergence_below, divergence_above;  ///< l ~ |Y_b - 1|^p, per side, lengths used for nu
  /// The same on every converged, non-degenerate length (the "nonlinear" flag ignored).
  DivergenceFit divergence_below_resolved, divergence_above_resolved;
  /// Why the fitted mu(I) law is not determined by its points (empty: it is; always empty for a
  /// given law): dof <= 1, i.e. no more than one residual to estimate errors from and to test the
  /// law's shape (3 parameters on 4 exact points fit to tight but meaningless errors, issue 28).
  /// calibration.json then withholds the law's errors ("error": null, the reason in words).
  std::string mu_fit_not_determined;
  /// Points of the mu(I) fit whose rate is biased: flagged "nonlinear", so the sinh fit's
  /// gamma_dot_inf carries the buffers' forcing, not the bulk rate alone. The law's errors are
  /// statistical and do not contain that bias: a warning says so. A profile whose input says its
  /// buffers carry no forcing (uniform shear, g = 0) is never listed.
  std::vector<std::string> mu_fit_biased_points;
  std::vector<std::string> warnings;
};

/// Steps 1-3. InputError if fewer than 3 (alpha fixed: 2) usable above-yield points (+1
/// unweighted) or no point for nu (unless allow_missing_nu). NumericalError if the mu or nu fit does not converge.
StepsResult calibrate(const std::vector<ProfileData>& profiles, const StepsOptions& options = {});

/// The warnings a caller prints for a mu(I) fit that is not determined or rests on biased points
/// (StepsResult::mu_fit_not_determined, mu_fit_biased_points; none when neither); `replaced`: a
/// later fit (the whole-profile fit of all parameters) replaced that law at the top level.
std::vector<std::string> mu_fit_warnings(const StepsResult& r, bool replaced);

}  // namespace nlrheo::calibration
