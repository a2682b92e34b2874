#pragma once
/// Fit of a bulk velocity profile by the paper's eq. (proloc) (Bouzid et al., PRL 111, 238301):
///
///   u(z) = u_center + gd z + (u_edge - gd H/2) / sinh(H/(2 ell)) * sinh(z/ell),   |z| <= H/2,
///
/// with gd = gamma_dot_inf (asymptotic shear rate) and ell (relaxation length) free, and
/// u(+-H/2) read off the profile by linear interpolation (u_edge = (u(H/2) - u(-H/2))/2,
/// u_center = (u(H/2) + u(-H/2))/2), then held fixed in the fit. The model passes through
/// u(+-H/2) exactly.
///
/// Internally the fit is dimensionless, zeta = z/(H/2), v = (u - u_center)/U, parameters
/// (g = gd (H/2)/U, q = ln(ell/(H/2))), so ell > 0 by construction; values and errors are
/// reported in gd and ell (delta method). The start is automatic: a scan of 120 values of
/// ln ell on [ln(H/2000), ln(50 H)] with gd solved in closed form at each (the model is linear
/// in gd at fixed ell), then Levenberg-Marquardt from the best scan point.
///
/// Errors include the uncertainty of u(+-H/2), which are data too: the covariance is the
/// linear propagation of the data noise through the whole estimator (sandwich form), which
/// reduces to (J^T J)^-1 when the edge values are exact. Unweighted (u_err empty): one sigma
/// for all points, estimated from the residual scatter of the same model with u(+-H/2) free
/// too (chi2_free / (points - 4); the fixed-edge residuals are not white, the two edge draws
/// shift the model coherently over each boundary layer). dof_effective is the expected chi2
/// of the fixed-edge fit for unit noise (compare chi2 with it for goodness of fit).
///
/// Diagnostics: `degenerate` when ell > H/2 (gd and ell
/// become fully correlated, the profile is nearly linear) or the fit failed; `correlated` when
/// |correlation| > 0.99 (geometry: ell above ~H/6 with fixed edges); or the fit
/// failed; `gamma_dot_edge` = u'(H/2) of the fitted profile and `edge_nonlinearity` =
/// |gamma_dot_edge - gd| / |gd|: the linearised (exponential) picture behind ell needs the
/// bulk edge inside the linear window (above yield, edge_nonlinearity << 1); see
/// linear_window_measure for the rheology-aware measure.
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "nlrheo/calibration/least_squares.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo::calibration {

struct SinhFit {
  double gamma_dot_inf = 0, gamma_dot_inf_err = 0, ell = 0, ell_err = 0;
  double covariance = 0;    ///< cov(gamma_dot_inf, ell)
  double correlation = 0;   ///< covariance / (gamma_dot_inf_err ell_err): the degeneracy diagnostic
  double u_edge = 0;        ///< (u(H/2) - u(-H/2))/2, read off the profile by interpolation
  double u_center = 0;      ///< (u(H/2) + u(-H/2))/2 (offset of the profile, kept fixed)
  double rms_residual = 0;  ///< sqrt(mean (u_model - u)^2) over the fitted points, velocity units
  std::size_t points = 0;   ///< points with |z| <= H/2 used in the fit
  bool converged = false;
  bool degenerate = false;  ///< ell > H/2, fit failed or errors not finite
  bool correlated = false;  ///< |correlation| > 0.99 (by geometry for ell above ~H/6; errors carry it)
  std::string message;
  // --- additions ---
  double chi2 = 0;           ///< sum ((u_model - u)/u_err)^2; unweighted: sum (u_model - u)^2
  double dof_effective = 0;  ///< expected chi2 for unit noise (see header)
  double sigma_estimate = std::numeric_limits<double>::quiet_NaN();  ///< unweighted: the
      ///< per-point sigma from the scatter (velocity units); NaN if weighted
  double condition_number = 0;  ///< of J^T J in the dimensionless parameters (g, ln ell)
  int iterations = 0;
  bool u_edge_extrapolated = false;  ///< +-H/2 outside the data range (within one spacing)
  double gamma_dot_edge = 0;         ///< u'(+-H/2) of the fitted profile (symmetric model)
  double edge_nonlinearity = 0;      ///< |gamma_dot_edge - gd| / |gd| (+inf if gd == 0)
};

/// The model itself (physical units). Stable for any ell > 0 (no overflow for ell << H).
double sinh_profile(double z, double gamma_dot_inf, double ell, double u_center, double u_edge, double H);

/// Fits u(z) = u_center + gd z + (u_edge - gd H/2)/sinh(H/(2 ell)) sinh(z/ell) on |z| <= H/2.
/// u_err empty: unweighted, errors from the residual scatter; else weights 1/u_err^2, errors
/// from those. Points with |z| > H/2 are not fitted but are used to interpolate u(+-H/2).
/// InputError: mismatched lengths, non-finite data, u_err <= 0, H <= 0, repeated z, fewer than
/// 3 points with |z| < H/2, or +-H/2 farther outside the data than one point spacing.
SinhFit fit_sinh_profile(std::span<const double> z, std::span<const double> u, std::span<const double> u_err,
                         double H);

/// Rheology-aware measure of how far the bulk edge is from the linear response that defines
/// ell: with I_edge = |gamma_dot_edge| d / sqrt(P_b/rho) (d = rho = 1),
///   Y_b > 1: |I_edge - I_loc(Y_b mu_c)| / I_loc(Y_b mu_c)
///   Y_b < 1: b I_edge^alpha / (mu_c (1 - Y_b))
/// Values << 1 mean the exponential (sinh) picture applies; O(1) or more: the bulk decay is
/// algebraic and ell reflects the buffer strength, not Y_b. +inf at Y_b == 1.
double linear_window_measure(const SinhFit& fit, const PowerLaw& law, double Y_b, double P_b);

class SinhFitWorkspace;
namespace detail {
/// The fit's start: 120 values of ln(ell/(H/2)) on [q_lo, q_hi], gd in closed form at each;
/// the least chi2 wins (dimensionless data, see fit_sinh_profile).
void scan_start(const std::vector<double>& zeta, const std::vector<double>& v, const std::vector<double>& sig,
                double ve, double q_lo, double q_hi, SinhFitWorkspace* ws, double* best_q, double* best_g);
}  // namespace detail

/// What fits of many profiles sampled at the same heights (a sweep's rows) can share; serves
/// one thread.
///  - the start scan's table of sinh ratios (and, unweighted, of zeta - S and its sums of
///    squares), which depend on the heights alone: results stay bit-identical to the call
///    without a workspace;
///  - with warm_start, the previous fit's ln(ell) as the start instead of the scan (after a
///    converged, non-degenerate fit on the same heights). Levenberg-Marquardt then ends at the
///    same minimum from a different path: parameters agree to its stopping rule (its stall
///    test accepts the minimum at ~1e-8 relative on the paper cell), not bit for bit.
class SinhFitWorkspace {
 public:
  explicit SinhFitWorkspace(bool warm = false) : warm_start(warm) {}
  bool warm_start = false;

 private:
  friend SinhFit fit_sinh_profile(std::span<const double>, std::span<const double>, std::span<const double>,
                                  double, SinhFitWorkspace*);
  friend void detail::scan_start(const std::vector<double>&, const std::vector<double>&,
                                 const std::vector<double>&, double, double, double, SinhFitWorkspace*,
                                 double*, double*);
  std::vector<double> scan_zeta_, scan_table_, scan_x_, scan_xx_;
  bool have_start_ = false;
  double start_q_ = 0;
};

/// The same fit, reusing `workspace` (may be null) across calls.
SinhFit fit_sinh_profile(std::span<const double> z, std::span<const double> u, std::span<const double> u_err,
                         double H, SinhFitWorkspace* workspace);

namespace detail {
/// sinh(a)/sinh(c) for |a| <= c, c > 0, without overflow.
double sinh_ratio(double a, double c);
/// The dimensionless problem: residuals (v_model(zeta_k; g, q) - v_k)/sigma_k with
/// v_model = g zeta + (v_edge - g) sinh(zeta e^-q)/sinh(e^-q); parameters p = (g, q).
LeastSquaresProblem sinh_problem(std::vector<double> zeta, std::vector<double> v, std::vector<double> sigma,
                                 double v_edge);
}  // namespace detail

}  // namespace nlrheo::calibration
