#include "nlrheo/calibration/rheology_fit.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "nlrheo/rheology/friction_law.hpp"
#include "validate.hpp"

namespace nlrheo::calibration {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Weighted linear fit of y = c0 + c1 x; returns chi2 (inf if singular).
double linear_fit(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w,
                  double& c0, double& c1) {
  double S = 0, Sx = 0, Sy = 0, Sxx = 0, Sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    S += w[k];
    Sx += w[k] * x[k];
    Sy += w[k] * y[k];
    Sxx += w[k] * x[k] * x[k];
    Sxy += w[k] * x[k] * y[k];
  }
  const double det = S * Sxx - Sx * Sx;
  if (!(det > 1e-14 * S * Sxx)) return kInf;
  c1 = (S * Sxy - Sx * Sy) / det;
  c0 = (Sy - c1 * Sx) / S;
  double chi2 = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double r = c0 + c1 * x[k] - y[k];
    chi2 += w[k] * r * r;
  }
  return chi2;
}

double corr(const Eigen::Matrix3d& c, int i, int j) {
  const double d = std::sqrt(c(i, i) * c(j, j));
  return d > 0 && std::isfinite(d) ? c(i, j) / d : kNaN;
}

}  // namespace

LeastSquaresProblem detail::mu_problem(std::vector<double> I, std::vector<double> mu,
                                       std::vector<double> sigma, std::optional<double> fixed_alpha) {
  struct Data {
    std::vector<double> lnI, mu, sigma;
    std::optional<double> alpha;
  };
  std::vector<double> lnI(I.size());
  for (std::size_t k = 0; k < I.size(); ++k) lnI[k] = std::log(I[k]);
  auto d = std::make_shared<const Data>(Data{std::move(lnI), std::move(mu), std::move(sigma), fixed_alpha});
  LeastSquaresProblem pr;
  pr.n_params = fixed_alpha ? 2 : 3;
  pr.n_residuals = d->mu.size();
  pr.residual = [d](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    const double mu_c = std::exp(p[0]), b = std::exp(p[1]);
    const double alpha = d->alpha ? *d->alpha : std::exp(p[2]);
    for (std::size_t k = 0; k < d->mu.size(); ++k)
      r[static_cast<Eigen::Index>(k)] = (mu_c + b * std::exp(alpha * d->lnI[k]) - d->mu[k]) / d->sigma[k];
  };
  pr.jacobian = [d](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
    const double mu_c = std::exp(p[0]), b = std::exp(p[1]);
    const double alpha = d->alpha ? *d->alpha : std::exp(p[2]);
    for (std::size_t k = 0; k < d->mu.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      const double bIa = b * std::exp(alpha * d->lnI[k]);
      J(i, 0) = mu_c / d->sigma[k];
      J(i, 1) = bIa / d->sigma[k];
      if (!d->alpha) J(i, 2) = bIa * d->lnI[k] * alpha / d->sigma[k];
    }
  };
  return pr;
}

MuFit fit_mu_power_law(std::span<const double> I, std::span<const double> mu, std::span<const double> mu_err,
                       std::optional<double> fixed_alpha) {
  const std::string fn = "fit_mu_power_law";
  internal::same_length(fn, "I", I.size(), "mu", mu.size());
  internal::sigmas(fn, "mu_err", mu_err, "I", I.size());
  internal::all_positive(fn, "I", I);
  internal::all_finite(fn, "mu", mu);
  if (fixed_alpha && !(std::isfinite(*fixed_alpha) && *fixed_alpha > 0)) {
    std::ostringstream os;
    os << "fixed_alpha = " << *fixed_alpha << ": must be finite and > 0";
    internal::fail(fn, os.str());
  }
  const std::size_t np = fixed_alpha ? 2 : 3;
  const bool weighted = !mu_err.empty();
  // Unweighted errors come from the scatter and need dof >= 1; weighted ones do not.
  internal::enough_points(fn, I.size(), weighted ? np : np + 1,
                          weighted ? "points (I, mu)" : "points (I, mu) with mu_err empty");

  const std::size_t n = I.size();
  std::vector<double> Iv(I.begin(), I.end()), muv(mu.begin(), mu.end()), sig(n, 1.0), w(n, 1.0);
  for (std::size_t k = 0; k < n; ++k) {
    if (weighted) sig[k] = mu_err[k];
    w[k] = 1.0 / (sig[k] * sig[k]);
  }

  // Start: scan alpha (or the fixed value), (mu_c, b) linear at each alpha.
  std::vector<double> alphas;
  if (fixed_alpha) {
    alphas.push_back(*fixed_alpha);
  } else {
    const int m = 80;
    for (int i = 0; i < m; ++i) alphas.push_back(std::exp(std::log(0.05) + std::log(100.0) * i / (m - 1)));
  }
  double best = kInf, best_any = kInf, a0 = alphas.front(), mc0 = 0, b0 = 0;
  double a_any = a0, mc_any = 0, b_any = 0;
  std::vector<double> x(n);
  for (double a : alphas) {
    for (std::size_t k = 0; k < n; ++k) x[k] = std::pow(Iv[k], a);
    double c0 = 0, c1 = 0;
    const double chi2 = linear_fit(x, muv, w, c0, c1);
    if (!std::isfinite(chi2)) continue;
    if (chi2 < best_any) {
      best_any = chi2;
      a_any = a;
      mc_any = c0;
      b_any = c1;
    }
    if (c0 > 0 && c1 > 0 && chi2 < best) {
      best = chi2;
      a0 = a;
      mc0 = c0;
      b0 = c1;
    }
  }
  std::string start_note;
  if (!std::isfinite(best)) {
    // No positive linear solution: start from the best one, clamped positive.
    double mean = 0;
    for (double m : muv) mean += m / static_cast<double>(n);
    a0 = a_any;
    mc0 = mc_any > 0 ? mc_any : std::max(0.5 * std::abs(mean), 1e-3);
    b0 = b_any > 0 ? b_any : std::max(0.5 * std::abs(mean), 1e-3);
    start_note = "; no start with mu_c > 0 and b > 0 found by the linearised scan";
  }

  const LeastSquaresProblem pr = detail::mu_problem(Iv, muv, sig, fixed_alpha);
  Eigen::VectorXd p0(static_cast<Eigen::Index>(np));
  p0[0] = std::log(mc0);
  p0[1] = std::log(b0);
  if (!fixed_alpha) p0[2] = std::log(a0);
  const LeastSquaresResult ls = solve_least_squares(pr, p0, {}, /*scale_by_residual=*/!weighted);

  Eigen::Vector3d val;
  val << std::exp(ls.params[0]), std::exp(ls.params[1]), fixed_alpha ? *fixed_alpha : std::exp(ls.params[2]);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const auto npi = static_cast<Eigen::Index>(np);
  cov.topLeftCorner(npi, npi) = val.head(npi).asDiagonal() * ls.covariance * val.head(npi).asDiagonal();
  auto est = [&](int i) { return ParamEstimate{val[i], std::sqrt(cov(i, i))}; };
  std::ostringstream os;
  os << ls.message << start_note;
  if (weighted && ls.dof > 0) os << "; chi2/dof = " << ls.chi2 / ls.dof;
  return MuFit{.mu_c = est(0),
               .b = est(1),
               .alpha = fixed_alpha ? ParamEstimate{*fixed_alpha, 0.0} : est(2),
               .covariance = cov,
               .chi2 = ls.chi2,
               .dof = ls.dof,
               .converged = ls.converged,
               .message = os.str(),
               .correlation_mu_c_b = corr(cov, 0, 1),
               .correlation_mu_c_alpha = fixed_alpha ? 0.0 : corr(cov, 0, 2),
               .correlation_b_alpha = fixed_alpha ? 0.0 : corr(cov, 1, 2),
               .condition_number = ls.condition_number,
               .iterations = ls.iterations};
}

LeastSquaresProblem detail::nu_problem(std::vector<double> Y, std::vector<double> ell,
                                       std::vector<double> sigma, double alpha) {
  struct Data {
    std::vector<double> g, ell, sigma;
  };
  // l(Y; nu) = sqrt(nu) l(Y; 1): the analytic lengths of the linearised law at nu = 1.
  // mu_c and b do not enter the power-law lengths; 1 and 1 are placeholders.
  const Rheology unit{PowerLaw{1.0, 1.0, alpha}, 1.0};
  std::vector<double> g(Y.size());
  for (std::size_t k = 0; k < Y.size(); ++k) g[k] = relaxation_length(unit, Y[k]);
  auto d = std::make_shared<const Data>(Data{std::move(g), std::move(ell), std::move(sigma)});
  LeastSquaresProblem pr;
  pr.n_params = 1;
  pr.n_residuals = d->g.size();
  pr.residual = [d](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    const double s = std::exp(0.5 * p[0]);
    for (std::size_t k = 0; k < d->g.size(); ++k)
      r[static_cast<Eigen::Index>(k)] = (s * d->g[k] - d->ell[k]) / d->sigma[k];
  };
  pr.jacobian = [d](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
    const double s = std::exp(0.5 * p[0]);
    for (std::size_t k = 0; k < d->g.size(); ++k)
      J(static_cast<Eigen::Index>(k), 0) = 0.5 * s * d->g[k] / d->sigma[k];
  };
  return pr;
}

NuFit fit_nu(std::span<const double> Y, std::span<const double> ell, std::span<const double> ell_err,
             double alpha) {
  const std::string fn = "fit_nu";
  internal::same_length(fn, "Y", Y.size(), "ell", ell.size());
  internal::sigmas(fn, "ell_err", ell_err, "Y", Y.size());
  internal::all_positive(fn, "Y", Y);
  internal::all_positive(fn, "ell", ell);
  if (!(std::isfinite(alpha) && alpha > 0)) {
    std::ostringstream os;
    os << "alpha = " << alpha << ": must be finite and > 0";
    internal::fail(fn, os.str());
  }
  NuFit out;
  for (std::size_t k = 0; k < Y.size(); ++k) {
    if (Y[k] == 1) {
      std::ostringstream os;
      os << "Y[" << k << "] = 1: must differ from 1 (the relaxation length diverges there)";
      internal::fail(fn, os.str());
    }
    (Y[k] < 1 ? out.points_below : out.points_above)++;
  }
  const bool weighted = !ell_err.empty();
  internal::enough_points(fn, Y.size(), weighted ? 1 : 2,
                          weighted ? "points (Y, ell)" : "points (Y, ell) with ell_err empty");

  const std::size_t n = Y.size();
  std::vector<double> Yv(Y.begin(), Y.end()), lv(ell.begin(), ell.end()), sig(n, 1.0);
  if (weighted) sig.assign(ell_err.begin(), ell_err.end());
  const LeastSquaresProblem pr = detail::nu_problem(Yv, lv, sig, alpha);

  // Closed-form start: l = sqrt(nu) g is linear in sqrt(nu).
  const Rheology unit{PowerLaw{1.0, 1.0, alpha}, 1.0};
  double sgl = 0, sgg = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double g = relaxation_length(unit, Yv[k]);
    const double w = 1.0 / (sig[k] * sig[k]);
    sgl += w * g * lv[k];
    sgg += w * g * g;
  }
  Eigen::VectorXd p0(1);
  p0[0] = 2.0 * std::log(sgl / sgg);
  const LeastSquaresResult ls = solve_least_squares(pr, p0, {}, /*scale_by_residual=*/!weighted);
  out.nu.value = std::exp(ls.params[0]);
  out.nu.error = out.nu.value * ls.errors[0];
  out.chi2 = ls.chi2;
  out.dof = ls.dof;
  out.converged = ls.converged;
  std::ostringstream os;
  os << ls.message;
  if (weighted && ls.dof > 0) os << "; chi2/dof = " << ls.chi2 / ls.dof;
  if (out.points_below == 0 || out.points_above == 0)
    os << "; points on one side of Y = 1 only (" << out.points_below << " below, " << out.points_above
       << " above): the l_< / l_> prefactor ratio sqrt(alpha) is untested";
  out.message = os.str();
  return out;
}

}  // namespace nlrheo::calibration
