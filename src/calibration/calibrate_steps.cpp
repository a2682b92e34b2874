// Steps 1-3 of a calibration (sinh fits, mu(I), nu from l(Y_b)); see
// include/nlrheo/calibration/calibrate_steps.hpp.
#include "nlrheo/calibration/calibrate_steps.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "nlrheo/calibration/rate_windows.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kAtYield = 1e-9;  // |Y_b - 1| below this: l diverges, no nu information
// A sinh fit's gamma_dot_inf this many standard errors from 0 below yield is flagged: the
// theory has none there (issue 14).
constexpr double kBelowYieldSigma = 3.0;

MuFit fit_subset(const std::vector<ProfileResult>& pr, const std::vector<std::size_t>& set,
                 const std::optional<double>& fixed_alpha, const MuFit* previous, bool weighted) {
  std::vector<double> I, mu, sig;
  for (std::size_t k : set) {
    I.push_back(pr[k].I), mu.push_back(pr[k].mu);
    if (weighted) {
      // Effective variance: the error of I enters through the slope of the law.
      double slope = 0;
      if (previous)
        slope = previous->alpha.value * previous->b.value * std::pow(pr[k].I, previous->alpha.value - 1);
      sig.push_back(std::hypot(pr[k].mu_err, slope * pr[k].I_err));
    }
  }
  if (weighted && std::any_of(sig.begin(), sig.end(), [](double s) { return !(s > 0) || !std::isfinite(s); }))
    sig.clear();
  return fit_mu_power_law(I, mu, sig, fixed_alpha);
}

// Weighted least-squares line y = a + g x: the two straight-line fits below (a linear bulk, the
// divergence in log-log). ok = false for fewer than 2 points or coincident x.
struct WeightedLine {
  bool ok = false;
  double slope = 0, intercept = 0, slope_variance = 0, chi2 = 0;  // slope_variance for unit-weight noise
};

WeightedLine fit_weighted_line(const std::vector<double>& x, const std::vector<double>& y,
                               const std::vector<double>& w) {
  WeightedLine l;
  double S = 0, Sx = 0, Sxx = 0, Sy = 0, Sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k)
    S += w[k], Sx += w[k] * x[k], Sxx += w[k] * x[k] * x[k], Sy += w[k] * y[k], Sxy += w[k] * x[k] * y[k];
  const double D = S * Sxx - Sx * Sx;
  if (x.size() < 2 || !(D > 0)) return l;
  l.ok = true;
  l.slope = (S * Sxy - Sx * Sy) / D;
  l.intercept = (Sxx * Sy - Sx * Sxy) / D;
  l.slope_variance = S / D;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double r = y[k] - l.intercept - l.slope * x[k];
    l.chi2 += r * r * w[k];
  }
  return l;
}

struct BulkSlope {
  double slope = 0, error = 0;
  std::size_t points = 0;
};

// Straight line u = a + g z over |z| <= H/2, weighted by u_err (unweighted if empty); the error
// is scaled by sqrt(chi2/dof) when that exceeds 1 (scatter beyond the errors).
BulkSlope bulk_slope(const std::vector<double>& z, const std::vector<double>& u,
                     const std::vector<double>& u_err, double H) {
  std::vector<double> x, y, w;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) <= 0.5 * H)
      x.push_back(z[k]), y.push_back(u[k]), w.push_back(u_err.empty() ? 1.0 : 1.0 / (u_err[k] * u_err[k]));
  BulkSlope b;
  b.points = x.size();
  const WeightedLine l = fit_weighted_line(x, y, w);
  if (b.points < 3 || !l.ok) {
    b.slope = b.error = std::numeric_limits<double>::quiet_NaN();
    return b;
  }
  b.slope = l.slope;
  const double red = l.chi2 / static_cast<double>(b.points - 2);
  b.error = std::sqrt(l.slope_variance) * (u_err.empty() ? std::sqrt(red) : std::sqrt(std::max(1.0, red)));
  return b;
}

// Weighted line through (ln|Y-1|, ln l); see DivergenceFit.
DivergenceFit fit_divergence(const std::vector<double>& Y, const std::vector<double>& ell,
                             const std::vector<double>& ell_err) {
  std::vector<double> x, y, w;
  for (std::size_t k = 0; k < Y.size(); ++k)
    x.push_back(std::log(std::fabs(Y[k] - 1))), y.push_back(std::log(ell[k])),
        w.push_back(ell_err.empty() ? 1.0 : std::pow(ell[k] / ell_err[k], 2));
  DivergenceFit d;
  d.points = Y.size();
  const WeightedLine l = fit_weighted_line(x, y, w);
  if (!l.ok) {
    d.exponent = d.exponent_err = d.prefactor = d.chi2 = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  d.exponent = l.slope, d.prefactor = std::exp(l.intercept), d.chi2 = l.chi2;
  d.exponent_err = d.points == 2 ? 0.0 : std::sqrt(l.slope_variance);
  if (ell_err.empty() && d.points > 2)
    d.exponent_err *= std::sqrt(d.chi2 / static_cast<double>(d.points - 2));
  return d;
}

// Steps 3 on: everything that needs the law (fitted or given): Y_b, the flags, nu from l(Y_b).
StepsResult finish_calibration(StepsResult res, const std::vector<bool>& has_errors,
                               const StepsOptions& options) {
  auto& pr = res.profiles;
  const MuFit& fit = res.mu_fit;
  // --- flags that need the law: Y_b, the linear window ---
  const PowerLaw law{fit.mu_c.value, fit.b.value, fit.alpha.value};
  for (auto& r : pr) {
    r.Y_b = r.mu / law.mu_c;
    r.linear_window =
        std::fabs(r.Y_b - 1) < kAtYield ? kInf : linear_window_measure(r.fit, law, r.Y_b, r.P_b);
    r.nonlinear = !(r.linear_window <= options.linear_window_max);
    if (r.nonlinear) r.flags.push_back("nonlinear");
    if (std::fabs(r.Y_b - 1) < kAtYield) r.flags.push_back("at_yield");
    // Below yield the theory has no bulk rate: a sinh fit that finds one reads a creep floor.
    if (r.Y_b < 1 && r.fit.converged && !r.degenerate &&
        std::fabs(r.fit.gamma_dot_inf) > kBelowYieldSigma * r.gamma_dot_inf_err)
      r.flags.push_back("gamma_dot_inf_below_yield");
  }

  // --- nu from l(Y_b) ---
  std::vector<std::size_t> nu_set;
  for (std::size_t k = 0; k < pr.size(); ++k) {
    const auto& r = pr[k];
    if (!r.fit.converged || std::fabs(r.Y_b - 1) < kAtYield || !(r.fit.ell > 0) || !std::isfinite(r.fit.ell))
      continue;
    if (!options.include_degenerate && (r.degenerate || r.nonlinear)) continue;
    nu_set.push_back(k);
  }
  const bool nu_weighted = std::all_of(nu_set.begin(), nu_set.end(), [&](std::size_t k) {
    return has_errors[k] && pr[k].ell_err > 0 && std::isfinite(pr[k].ell_err);
  });
  auto nu_at = [&](double mu_c, double alpha) {
    std::vector<double> Y, ell, err;
    for (std::size_t k : nu_set) {
      Y.push_back(pr[k].mu / mu_c), ell.push_back(pr[k].fit.ell);
      if (nu_weighted) err.push_back(pr[k].ell_err);
    }
    return fit_nu(Y, ell, err, alpha);
  };
  if ((nu_set.empty() || (!nu_weighted && nu_set.size() < 2)) && options.allow_missing_nu) {
    // The caller has another estimator of nu (the non-local fit): report the gap, not an error.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    res.nu = {nan, nan};
    res.nu_error_statistical = res.nu_error_propagated = nan;
    res.covariance.topLeftCorner<3, 3>() = fit.covariance;
    res.covariance.row(3).setConstant(nan), res.covariance.col(3).setConstant(nan);
    // all_flowing data (uniform shear) have no relaxation lengths by construction: not a warning.
    if (!options.all_flowing)
      res.warnings.push_back(
          fmt::format("no linear estimate of nu: {} profiles usable for l(Y_b) (linear regime, "
                      "non-degenerate, Y_b != 1)",
                      nu_set.size()));
    return res;
  }
  if (nu_set.empty() || (!nu_weighted && nu_set.size() < 2))
    throw InputError(
        fmt::format("{} profiles usable for nu (linear regime, non-degenerate, Y_b != 1): need at least "
                    "{}{}; --mu-only fits mu(I) alone",
                    nu_set.size(), nu_weighted ? 1 : 2,
                    options.include_degenerate ? "" : " (--include-degenerate uses flagged fits too)"));
  res.nu_fit = nu_at(law.mu_c, law.alpha);
  res.nu_weighted = nu_weighted;
  if (!res.nu_fit.converged) throw NumericalError("nu fit did not converge: " + res.nu_fit.message);
  for (std::size_t k : nu_set) pr[k].in_nu_fit = true;
  // The divergence check, on the lengths used for nu and on every resolved length (the
  // "nonlinear" flag included: a length set partly by the buffers still diverges if the bulk does).
  std::vector<std::size_t> resolved_set;
  for (std::size_t k = 0; k < pr.size(); ++k)
    if (pr[k].fit.converged && !pr[k].degenerate && std::fabs(pr[k].Y_b - 1) >= kAtYield &&
        pr[k].ell_err > 0 && std::isfinite(pr[k].ell_err))
      resolved_set.push_back(k);
  for (int side = 0; side < 4; ++side) {
    std::vector<double> Y, ell, err;
    const bool all = side >= 2;
    for (std::size_t k : all ? resolved_set : nu_set) {
      const double y = pr[k].mu / law.mu_c;
      const bool below = side % 2 == 0;
      if (below != (y < 1)) continue;
      // Above yield l_> sqrt(alpha/Y) is the pure power of (Y - 1) (l_> itself carries sqrt(Y)).
      const double reduce = below ? 1.0 : std::sqrt(law.alpha / y);
      Y.push_back(y), ell.push_back(pr[k].fit.ell * reduce);
      if (all || nu_weighted) err.push_back(pr[k].ell_err * reduce);
    }
    DivergenceFit* out[4] = {&res.divergence_below, &res.divergence_above, &res.divergence_below_resolved,
                             &res.divergence_above_resolved};
    *out[side] = fit_divergence(Y, ell, err);
  }

  // Propagation of the (mu_c, b, alpha) covariance into nu (b does not enter l(Y_b)).
  Eigen::RowVector3d J = Eigen::RowVector3d::Zero();
  {
    const double h = 1e-6 * law.mu_c;
    J(0) = (nu_at(law.mu_c + h, law.alpha).nu.value - nu_at(law.mu_c - h, law.alpha).nu.value) / (2 * h);
    if (!options.fixed_alpha) {
      const double ha = 1e-6 * law.alpha;
      J(2) = (nu_at(law.mu_c, law.alpha + ha).nu.value - nu_at(law.mu_c, law.alpha - ha).nu.value) / (2 * ha);
    }
  }
  const Eigen::Matrix3d& C = fit.covariance;
  const double var_prop = (J * C * J.transpose())(0, 0);
  res.nu_error_statistical = res.nu_fit.nu.error;
  res.nu_error_propagated = std::sqrt(std::max(0.0, var_prop));
  res.nu = {res.nu_fit.nu.value, std::hypot(res.nu_error_statistical, res.nu_error_propagated)};
  res.covariance.topLeftCorner<3, 3>() = C;
  const Eigen::RowVector3d cross = J * C;
  res.covariance.block<1, 3>(3, 0) = cross;
  res.covariance.block<3, 1>(0, 3) = cross.transpose();
  res.covariance(3, 3) = res.nu.error * res.nu.error;
  return res;
}

// Step 1 for one profile: mu, the sinh fit (with its block bootstrap), I, and the flags that
// need no law.
ProfileResult measure_profile(const ProfileData& p) {
  ProfileResult r;
  r.source = p.source, r.tau = p.tau, r.P_b = p.P_b, r.H = p.H, r.Delta = p.Delta;
  r.u_err_kind = p.u_err_kind;
  r.no_buffer_forcing = p.no_buffer_forcing;
  r.mu = p.tau / p.P_b;
  r.mu_err = r.mu * std::hypot(p.tau_err / p.tau, p.P_b_err / p.P_b);
  try {
    r.fit = fit_sinh_profile(p.z, p.u, p.u_err, p.H);
  } catch (const InputError& e) {
    throw InputError(fmt::format("'{}': {}", p.source, e.what()));
  }
  r.ell_err = r.fit.ell_err, r.gamma_dot_inf_err = r.fit.gamma_dot_inf_err;
  if (p.u_blocks.size() >= 2 && r.fit.converged) {
    r.bootstrap = bootstrap_sinh_fit(p.z, p.u_blocks, p.u_err, p.H);
    // The larger error: the fit's assumes independent bins, the bootstrap is coarse with few blocks.
    if (std::isfinite(r.bootstrap.ell_err)) r.ell_err = std::max(r.ell_err, r.bootstrap.ell_err);
    if (std::isfinite(r.bootstrap.gamma_dot_inf_err))
      r.gamma_dot_inf_err = std::max(r.gamma_dot_inf_err, r.bootstrap.gamma_dot_inf_err);
  }
  const double scale = p.d / std::sqrt(p.P_b / p.rho);
  r.I = std::fabs(r.fit.gamma_dot_inf) * scale;
  r.I_err = r.gamma_dot_inf_err * scale;
  // Degenerate here means l > H/2, l below the bin spacing, or no fit: fit_sinh_profile's own flag also fires for
  // |corr(gd, l)| > 0.99, which a precise small-amplitude profile reaches with l still
  // determined to 1e-7; that is reported as "correlated", not excluded.
  // A length below the data's spacing is not resolved by the profile either (a DEM profile
  // with a kink at the bulk edge gives l -> 0).
  const double spacing = min_bin_spacing(p.z);
  const bool unresolved = r.fit.converged && r.fit.ell < spacing;
  r.degenerate = !r.fit.converged || !(r.fit.ell <= 0.5 * p.H) || unresolved;
  if (!r.fit.converged) r.flags.push_back("fit_failed");
  if (unresolved) r.flags.push_back("unresolved");
  if (r.degenerate) r.flags.push_back("degenerate");
  if (unresolved || (!(r.fit.ell <= 0.5 * p.H) && !std::isnan(r.fit.ell))) {
    // l > H/2 or l below the spacing: either way the bulk is a straight line within its
    // errors (boundary layers wider than the bulk, or thinner than a bin), and the fixed-edge
    // sinh form does not pin gd_inf (for l > H/2 only (u_edge - gd H/2)/l^2 is determined,
    // and it is ~0). A linear bulk has gd_inf = its slope: I from a weighted straight line
    // over |z| <= H/2.
    const BulkSlope bs = bulk_slope(p.z, p.u, p.u_err, p.H);
    if (bs.points >= 3 && std::isfinite(bs.slope) && std::isfinite(bs.error)) {
      r.linear_bulk = true;
      r.I = std::fabs(bs.slope) * scale, r.I_err = bs.error * scale;
      r.flags.push_back("linear_bulk");
    }
  }
  if (r.fit.correlated) r.flags.push_back("correlated");
  return r;
}

// mu(I) given: no selection, no fit; its covariance as given (zero when unknown).
void take_given_law(StepsResult& res, const StepsOptions& options) {
  const PowerLaw& g = *options.given_law;
  const Eigen::Matrix3d& C = options.given_law_covariance;
  auto sd = [&](int k) { return std::sqrt(std::max(0.0, C(k, k))); };
  res.mu_fit.mu_c = {g.mu_c, sd(0)}, res.mu_fit.b = {g.b, sd(1)}, res.mu_fit.alpha = {g.alpha, sd(2)};
  res.mu_fit.covariance = C;
  res.mu_fit.converged = true;
  res.mu_fit.message = fmt::format("given ({}), not fitted", options.given_law_source);
}

// Step 2: mu(I) on the above-yield points (selection documented in the header).
void fit_mu_law(StepsResult& res, const std::vector<bool>& has_errors, const StepsOptions& options) {
  auto& pr = res.profiles;
  const std::size_t n_free = options.fixed_alpha ? 2 : 3;
  std::vector<std::size_t> candidates;
  for (std::size_t k = 0; k < pr.size(); ++k)
    if ((pr[k].fit.converged || pr[k].linear_bulk) && pr[k].I > 0 && std::isfinite(pr[k].I) &&
        (options.include_degenerate || !pr[k].degenerate || pr[k].linear_bulk))
      candidates.push_back(k);
  std::sort(candidates.begin(), candidates.end(),
            [&](std::size_t a, std::size_t b) { return pr[a].mu > pr[b].mu; });
  if (candidates.size() < n_free + 1)
    throw InputError(fmt::format(
        "{} usable profiles for mu(I) (flowing, non-degenerate fit): need at least {}{}", candidates.size(),
        n_free + 1, options.include_degenerate ? "" : " (--include-degenerate uses degenerate fits too)"));
  const bool weighted =
      std::all_of(candidates.begin(), candidates.end(), [&](std::size_t k) { return has_errors[k]; });
  // Grow the set from the top by mu: start from the fewest points that determine the law (the
  // n_free + 1 of highest mu, the surest to be above yield), then add the next point by mu while
  // it lies above the current fit's mu_c, refitting each time; finally drop from the bottom any
  // point the last fit puts below mu_c. Why not "every point above mu_c" from half the points:
  // a creeping below-yield run has a small I with a small error too (gd_inf ~ 1e-4 in our DEM);
  // once inside the starting set it drags mu_c below its own mu and stays. Why not a fixed top
  // set: repeated runs at the highest stresses cluster in I and leave the law undetermined.
  // The start: the fewest top points that determine the law. Repeated runs at the highest
  // stresses can cluster in I, and a fit of n_free + 1 such points can run to mu_c ~ 1e-14 with
  // an infinite error (seen on the symmetric-cell DEM campaign); the start then takes the next
  // point by mu until the fit has a finite mu_c error (an exact fit may report NaN: accepted).
  auto determined = [&](const MuFit& f) {
    return f.converged && f.mu_c.value > 0 && !std::isinf(f.mu_c.error);
  };
  std::size_t start = options.all_flowing ? candidates.size() : n_free + 1;
  std::vector<std::size_t> set(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(start));
  MuFit fit = fit_subset(pr, set, options.fixed_alpha, nullptr, weighted);
  int rounds = 1;
  while (!determined(fit) && start < candidates.size()) {
    set.push_back(candidates[start++]);
    fit = fit_subset(pr, set, options.fixed_alpha, nullptr, weighted);
    ++rounds;
  }
  for (std::size_t i = start; i < candidates.size(); ++i) {
    if (!(pr[candidates[i]].mu > fit.mu_c.value)) break;
    std::vector<std::size_t> trial = set;
    trial.push_back(candidates[i]);
    const MuFit f = fit_subset(pr, trial, options.fixed_alpha, &fit, weighted);
    ++rounds;
    if (!f.converged) {
      res.warnings.push_back(fmt::format("mu(I) fit with '{}' added did not converge: kept {} points",
                                         pr[candidates[i]].source, set.size()));
      break;
    }
    set = std::move(trial), fit = f;
  }
  while (!options.all_flowing && set.size() > start && !(pr[set.back()].mu > fit.mu_c.value)) {
    set.pop_back();
    fit = fit_subset(pr, set, options.fixed_alpha, &fit, weighted);
    ++rounds;
  }
  std::sort(set.begin(), set.end());
  const int selection_rounds = rounds;
  if (weighted) fit = fit_subset(pr, set, options.fixed_alpha, &fit, weighted);  // weights from the final law
  if (!fit.converged) throw NumericalError("mu(I) fit did not converge: " + fit.message);
  res.mu_fit = fit, res.selection_rounds = selection_rounds;
  for (std::size_t k : set) pr[k].in_mu_fit = true;
}

// After the flags: whether the fitted mu(I) law is determined by its points and whether it
// rests on a biased one (StepsResult::mu_fit_not_determined, mu_fit_biased_points). The
// warnings are worded by the caller, who knows whether a later fit replaced this law
// (mu_fit_warnings).
void assess_mu_fit(StepsResult& res, const StepsOptions& options) {
  std::size_t points = 0;
  for (const auto& p : res.profiles) {
    points += p.in_mu_fit;
    // Without buffer forcing (g = 0) there is no forcing for the rate to carry: the flag then
    // says only that the sinh shape is not in its linear window, not that mu(I) is biased.
    if (p.in_mu_fit && p.nonlinear && !p.no_buffer_forcing) res.mu_fit_biased_points.push_back(p.source);
  }
  const int n_free = options.fixed_alpha ? 2 : 3;
  if (res.mu_fit.dof <= 1)
    res.mu_fit_not_determined = fmt::format(
        "{} parameters on {} points (dof {}): {} to estimate errors from or to test the law's shape", n_free,
        points, res.mu_fit.dof, res.mu_fit.dof == 1 ? "one residual" : "no residual");
}

}  // namespace

StepsResult calibrate(const std::vector<ProfileData>& profiles, const StepsOptions& options) {
  StepsResult res;
  std::vector<bool> has_errors;
  for (const auto& p : profiles) {
    res.profiles.push_back(measure_profile(p));
    has_errors.push_back(!p.u_err.empty() || res.profiles.back().mu_err > 0);
  }
  if (options.given_law) {
    take_given_law(res, options);
    return finish_calibration(std::move(res), has_errors, options);
  }
  fit_mu_law(res, has_errors, options);
  res = finish_calibration(std::move(res), has_errors, options);
  assess_mu_fit(res, options);
  return res;
}

std::vector<std::string> mu_fit_warnings(const StepsResult& r, bool replaced) {
  std::vector<std::string> out;
  // Loud on purpose: a law from too few or biased points looks as converged as any other.
  const std::string fate = replaced ? "the top level is the whole-profile fit's, which does not rest on it"
                                    : "--nonlinear-fit all fits the law to the whole profiles instead";
  if (!r.mu_fit_not_determined.empty())
    out.push_back(fmt::format("mu(I) fit from the sinh fits not determined: {}; its errors are withheld ({})",
                              r.mu_fit_not_determined, fate));
  if (!r.mu_fit_biased_points.empty()) {
    std::size_t points = 0;
    for (const auto& p : r.profiles) points += p.in_mu_fit;
    out.push_back(fmt::format(
        "mu(I) fit from the sinh fits rests on {} of {} points flagged 'nonlinear' ({}): their rate carries "
        "the buffers' forcing, a bias its errors do not contain ({})",
        r.mu_fit_biased_points.size(), points, fmt::join(r.mu_fit_biased_points, ", "), fate));
  }
  return out;
}

}  // namespace nlrheo::calibration
