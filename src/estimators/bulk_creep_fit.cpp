// The bulk_creep estimator of nu; see include/nlrheo/estimators/bulk_creep_fit.hpp.
#include "nlrheo/estimators/bulk_creep_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/estimators/bulk_creep_model.hpp"
#include "nlrheo/estimators/bulk_law.hpp"

namespace nlrheo {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Relative residuals with a mean square at or below this fit the data exactly (rms 1e-10).
constexpr double kExactRelativeChi2 = 1e-20;
// Relative step of the law parameters for the propagation of their covariance.
constexpr double kLawStep = 1e-5;

/// A run enters the combination when its fit converged with a finite statistical error below
/// nu itself (a flat bulk, e.g. uniform shear, does not determine nu: its error is huge or
/// infinite).
bool determined(const BulkCreepRun& r) {
  const double e = r.nu_err_scaled;
  return r.converged && e > 0 && std::isfinite(e) && e < r.nu;
}

}  // namespace

double scatter_term(double statistical, double birge_ratio) {
  return birge_ratio > 1 && std::isfinite(birge_ratio)
             ? statistical * std::sqrt(birge_ratio * birge_ratio - 1)
             : 0.0;
}

double BulkCreepRun::total_error() const { return std::hypot(nu_err_scaled, nu_err_law); }

BulkCreepRun fit_bulk_creep(const calibration::ProfileData& p, const PowerLaw& law,
                            const Eigen::Matrix3d& law_cov, const BulkCreepOptions& o) {
  return fit_bulk_creep(p, law, law_cov, o, gradient_bulk_law());
}

BulkCreepRun fit_bulk_creep(const calibration::ProfileData& p, const PowerLaw& law,
                            const Eigen::Matrix3d& law_cov, const BulkCreepOptions& o,
                            const BulkLaw& law_model) {
  BulkCreepRun run;
  run.source = p.source;
  const double mu_b = p.tau / p.P_b;
  run.Y_b = mu_b / law.mu_c;
  run.above_yield = run.Y_b > 1;
  run.z_edge = 0.5 * p.H - o.margin * p.d;  // margin and window are in grain diameters
  run.nu = run.nu_err = run.nu_err_scaled = run.nu_err_law = kNaN;
  std::unique_ptr<BulkCreepModel> model;
  try {
    model = std::make_unique<BulkCreepModel>(p, o, law_model);
  } catch (const InputError& e) {  // an unusable profile is a result: the run is left out
    run.message = e.what();
    return run;
  }
  run.data = model->data();
  const auto& w = run.data;
  run.windows = static_cast<int>(w.size());
  const bool weighted = model->weighted();
  const std::vector<double>& sigma = model->sigma();

  const Eigen::Index np = run.above_yield ? 4 : 3;
  const Eigen::VectorXd x0 = model->start(o.start_nu, run.above_yield);
  std::string last_why;
  auto residual_with = [&](const PowerLaw& base, const Eigen::VectorXd& x, Eigen::VectorXd& r) {
    model->residuals(base, x, r, &last_why);
  };
  calibration::LeastSquaresProblem prob;
  prob.n_params = static_cast<std::size_t>(np);
  prob.n_residuals = w.size();
  prob.residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r) { residual_with(law, x, r); };
  if (w.size() <= static_cast<std::size_t>(np)) {
    run.message = fmt::format("{} windows for {} parameters: need more bins in the bulk", w.size(), np);
    return run;
  }
  calibration::LeastSquaresOptions lso = o.least_squares;
  // Unweighted residuals are relative: chi2 <= 1e-20 per window is an exact fit (noise-free data).
  if (!weighted)
    lso.chi2_floor = std::max(lso.chi2_floor, kExactRelativeChi2 * static_cast<double>(w.size()));
  const auto lm = calibration::solve_least_squares(prob, x0, lso, !weighted);
  run.iterations = lm.iterations;
  run.chi2 = lm.chi2, run.dof = lm.dof;
  run.reduced_chi2 = lm.dof > 0 ? lm.chi2 / lm.dof : kNaN;
  run.converged = lm.converged && lm.residuals.allFinite();
  run.message =
      lm.converged ? lm.message : lm.message + (last_why.empty() ? "" : "; last solve: " + last_why);
  run.nu = std::exp(lm.params[0]);
  run.I_lo = std::exp(lm.params[1]), run.I_hi = std::exp(lm.params[2]);
  run.I_b = np == 4 ? std::exp(lm.params[3]) : 0.0;
  run.nu_err = run.nu * std::sqrt(std::max(0.0, lm.covariance(0, 0)));
  run.nu_err_scaled = run.nu_err * (weighted && run.reduced_chi2 > 1 ? std::sqrt(run.reduced_chi2) : 1.0);
  if (!run.converged) return run;
  {
    Eigen::VectorXd r(static_cast<Eigen::Index>(w.size()));
    residual_with(law, lm.params, r);
    run.model_gamma_dot.resize(w.size());
    for (std::size_t i = 0; i < w.size(); ++i)
      run.model_gamma_dot[i] = w.gamma_dot[i] + sigma[i] * r[static_cast<Eigen::Index>(i)];
  }
  // d x / d theta = -(J^T J)^-1 J^T dr/dtheta at the optimum (implicit-function theorem on the
  // normal equations, Gauss-Newton), theta = (mu_c, b, alpha); var(nu) = nu^2 g C g^T.
  if (law_cov.allFinite() && law_cov.diagonal().maxCoeff() > 0) {
    const Eigen::MatrixXd& J = lm.jacobian;
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    Eigen::RowVector3d g = Eigen::RowVector3d::Zero();
    for (int a = 0; a < 3; ++a) {
      if (!(law_cov(a, a) > 0)) continue;
      const double v = a == 0 ? law.mu_c : a == 1 ? law.b : law.alpha, h = kLawStep * v;
      PowerLaw lp = law, lmn = law;
      (a == 0 ? lp.mu_c : a == 1 ? lp.b : lp.alpha) += h;
      (a == 0 ? lmn.mu_c : a == 1 ? lmn.b : lmn.alpha) -= h;
      Eigen::VectorXd rp(static_cast<Eigen::Index>(w.size())), rm(static_cast<Eigen::Index>(w.size()));
      residual_with(lp, lm.params, rp);
      residual_with(lmn, lm.params, rm);
      if (!rp.allFinite() || !rm.allFinite()) continue;
      const Eigen::VectorXd dr = (rp - rm) / (2 * h);
      const Eigen::VectorXd dx = -JtJ.ldlt().solve(J.transpose() * dr);
      g[a] = run.nu * dx[0];
    }
    run.nu_gradient_law = {g[0], g[1], g[2]};
    run.nu_err_law = std::sqrt(std::max(0.0, (g * law_cov * g.transpose())(0, 0)));
  } else {
    run.nu_err_law = 0;
  }
  return run;
}

BulkCreepResult fit_bulk_creep_all(const std::vector<calibration::ProfileData>& profiles, const PowerLaw& law,
                                   const Eigen::Matrix3d& law_cov, const BulkCreepOptions& o) {
  return fit_bulk_creep_all(profiles, law, law_cov, o, gradient_bulk_law());
}

BulkCreepResult fit_bulk_creep_all(const std::vector<calibration::ProfileData>& profiles, const PowerLaw& law,
                                   const Eigen::Matrix3d& law_cov, const BulkCreepOptions& o,
                                   const BulkLaw& law_model) {
  if (!(o.margin >= 0) || !std::isfinite(o.margin))
    throw InputError(fmt::format("bulk_creep margin = {}: must be >= 0 (grain diameters)", o.margin));
  if (!(o.window > 0) || !std::isfinite(o.window))
    throw InputError(fmt::format("bulk_creep window = {}: must be > 0 (grain diameters)", o.window));
  BulkCreepResult res;
  // The mean of ln nu weighted by the statistical errors (the fit is in ln nu, so its errors
  // are relative); the law's error, common to every run, is added once from the weighted
  // gradients, so neither the weights nor the chi2 of the runs about the mean absorb it.
  double sw = 0, swx = 0;
  Eigen::RowVector3d g = Eigen::RowVector3d::Zero();
  for (const auto& p : profiles) {
    if (!(o.margin * p.d < 0.5 * p.H))
      throw InputError(
          fmt::format("bulk_creep margin = {}: must be < H/2 = {} ('{}')", o.margin, 0.5 * p.H, p.source));
    res.runs.push_back(fit_bulk_creep(p, law, law_cov, o, law_model));
    auto& r = res.runs.back();
    r.used = determined(r);
    if (!r.used) continue;
    const double w = std::pow(r.nu / r.nu_err_scaled, 2);
    sw += w, swx += w * std::log(r.nu);
    g += w * Eigen::RowVector3d(r.nu_gradient_law[0], r.nu_gradient_law[1], r.nu_gradient_law[2]) / r.nu;
    ++res.n_used;
  }
  if (res.n_used == 0) {
    res.value = res.error = res.error_statistical = res.error_scatter = res.error_law = res.birge_ratio =
        kNaN;
  } else {
    const double ln_mean = swx / sw;
    res.value = std::exp(ln_mean);
    for (const auto& r : res.runs)
      if (r.used) res.chi2 += std::pow((std::log(r.nu) - ln_mean) * r.nu / r.nu_err_scaled, 2);
    g /= sw;  // d ln(value) / d theta
    const double rel_stat = 1 / std::sqrt(sw),
                 rel_law = std::sqrt(std::max(0.0, (g * law_cov * g.transpose())(0, 0)));
    // The scatter of the runs about the mean, as its own term (docs/nu_estimators.md#errors): the
    // Birge ratio B = sqrt(chi2/(n-1)); when B > 1 the statistical error times sqrt(B^2 - 1), so
    // that statistical and scatter together are B times the statistical error.
    res.birge_ratio = res.n_used > 1 ? std::sqrt(res.chi2 / (res.n_used - 1)) : kNaN;
    res.error_statistical = res.value * rel_stat;
    res.error_scatter = scatter_term(res.error_statistical, res.birge_ratio);
    res.error_law = res.value * rel_law;
    res.error = std::sqrt(res.error_statistical * res.error_statistical +
                          res.error_scatter * res.error_scatter + res.error_law * res.error_law);
  }
  const std::string a = law_model.parameter();
  res.parameter = a;
  res.method = fmt::format(
      "per run: {} solved across the bulk |z| <= H/2 - {} d only, Dirichlet {} at its edges (fitted, "
      "pinned by the edge windows), I_b = 0 below yield and free above, fitted to the shear rates of {} d "
      "windows (block errors); combined: mean of ln {} over the runs weighted by their statistical errors, "
      "the mu(I) error added once (common to all runs)",
      law_model.description(), o.margin, law_model.edge_variable(), o.window, a);
  return res;
}

}  // namespace nlrheo
