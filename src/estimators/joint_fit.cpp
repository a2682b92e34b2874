// The joint calibration of one law to uniform shear, bulk creep and incline thresholds, and its
// leave-one-out table; see include/nlrheo/estimators/joint_fit.hpp and docs/joint_fit.md.
#include "nlrheo/estimators/joint_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "joint_problem.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo {
namespace {
using namespace joint_internal;

struct Solved {
  Vec p, r;
  Mat J;
  bool converged = true;
  int iterations = 0;
  std::string message;
};

Solved solve(const Problem& pr, const JointOptions& o) {
  Solved s;
  s.p = pr.p0();
  if (pr.n_params() == 0) {  // nothing to fit: the residuals at the given law
    pr.residual(s.p, s.r);
    s.J = Mat::Zero(s.r.size(), 0);
    s.message = "no free parameter: evaluated";
    s.converged = s.r.allFinite();
    return s;
  }
  calibration::LeastSquaresProblem lp;
  lp.n_params = pr.n_params(), lp.n_residuals = pr.n_rows();
  lp.residual = [&](const Vec& p, Vec& r) { pr.residual(p, r); };
  lp.jacobian = [&](const Vec& p, Mat& J) { pr.jacobian(p, J); };
  calibration::LeastSquaresOptions lso = o.least_squares;
  lso.covariance = false;
  const auto lm = calibration::solve_least_squares(lp, s.p, lso, /*scale_by_residual=*/false);
  s.p = lm.params, s.r = lm.residuals, s.J = lm.jacobian;
  s.converged = lm.converged && lm.residuals.allFinite();
  s.iterations = lm.iterations, s.message = lm.message;
  pr.store_nuisances(s.p);
  return s;
}

/// The law's block of the inverse information H (law parameters first, nf of them): the Schur
/// complement of the nuisances' block, whose pseudo-inverse drops a nuisance the data do not
/// pin (e.g. a bulk rate I_b -> 0), which then moves nothing of the law. NaN when the law's
/// block is singular.
Mat law_covariance(const Mat& H, Eigen::Index nf) {
  const Eigen::Index nn = H.rows() - nf;
  Mat S = H.topLeftCorner(nf, nf);
  if (nn > 0) {
    const Eigen::SelfAdjointEigenSolver<Mat> es(H.bottomRightCorner(nn, nn));
    const Vec ev = es.eigenvalues();
    const double cut = 1e-12 * std::max(ev.cwiseAbs().maxCoeff(), 1e-300);
    Vec inv = Vec::Zero(nn);
    for (Eigen::Index i = 0; i < nn; ++i)
      if (ev[i] > cut) inv[i] = 1 / ev[i];
    const Mat Hnn_pinv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    S -= H.topRightCorner(nf, nn) * Hnn_pinv * H.bottomLeftCorner(nn, nf);
  }
  if (nf == 0) return S;
  const Eigen::SelfAdjointEigenSolver<Mat> es(S);
  const Vec ev = es.eigenvalues();
  if (!(ev.minCoeff() > 1e-12 * std::max(ev.cwiseAbs().maxCoeff(), 1e-300)))
    return Mat::Constant(nf, nf, kNaN);
  return es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
}

/// The set's misfit from a fit's residuals (rows of the fitted sets in order).
JointSetResult set_from_residuals(const Context& c, JointSet set, const Vec& r, std::size_t& row,
                                  const Vec& t) {
  JointSetResult s;
  s.set = set, s.present = true, s.fitted = true;
  auto take = [&](std::size_t n) {
    const double x = r.segment(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(n)).squaredNorm();
    row += n;
    return x;
  };
  if (set == JointSet::UniformShear) {
    s.points = static_cast<int>(c.data.mu_points.size());
    s.chi2 = take(c.data.mu_points.size());
  } else if (set == JointSet::BulkCreep) {
    for (std::size_t k = 0; k < c.bulk.size(); ++k) {
      JointRun run;
      run.source = c.bulk[k].profile().source;
      run.above_yield = c.above[k];
      run.Y_b = c.bulk[k].mu_b() / c.options.start[0];
      run.windows = static_cast<int>(c.bulk[k].size());
      run.chi2 = take(c.bulk[k].size());
      run.I_lo = std::exp(c.nuisance[k][0]), run.I_hi = std::exp(c.nuisance[k][1]);
      run.I_b = c.above[k] ? std::exp(c.nuisance[k][2]) : 0.0;
      s.points += run.windows, s.chi2 += run.chi2;
      s.runs.push_back(run);
    }
  } else {
    const auto& br = c.data.brackets;
    s.points = static_cast<int>(br.size());
    s.chi2 = take(br.size());
    s.inside = 0;
    const std::array<double, 2> tp{t[0], t[nu_index(c.model)]};
    for (const auto& b : br) {
      const double f = calibration::threshold_theta_stop(threshold_model(c.model), tp, b.h);
      s.theta_model.push_back(f);
      s.inside += (std::isnan(b.theta_stopped) || f >= b.theta_stopped) &&
                  (std::isnan(b.theta_flowing) || f <= b.theta_flowing);
    }
  }
  return s;
}

std::array<bool, kJointSets> present_sets(const JointData& d) {
  return {!d.mu_points.empty(), !d.creep_profiles.empty(), !d.brackets.empty()};
}

void validate(const JointData& d, JointModel m, const JointOptions& o, Use use) {
  const auto names = joint_parameter_names(m);
  if (o.start.size() != names.size())
    throw InputError(fmt::format("joint fit: start has {} values: the {} model needs {} ({})", o.start.size(),
                                 m == JointModel::Gradient ? "gradient" : "ngf", names.size(),
                                 fmt::join(names, ", ")));
  for (std::size_t j = 0; j < names.size(); ++j)
    if (!(o.start[j] > 0) || !std::isfinite(o.start[j]))
      throw InputError(
          fmt::format("joint fit: start {} = {}: must be a finite number > 0", names[j], o.start[j]));
  if (!o.fixed.empty() && o.fixed.size() != names.size())
    throw InputError(fmt::format("joint fit: fixed has {} flags: the model has {} parameters", o.fixed.size(),
                                 names.size()));
  if (!(o.undetermined_ln_error > 0))
    throw InputError(
        fmt::format("joint fit: undetermined_ln_error = {}: must be > 0", o.undetermined_ln_error));
  for (const auto& q : d.mu_points)
    if (!(q.I > 0) || !std::isfinite(q.I) || !std::isfinite(q.mu) || !(q.sigma > 0) ||
        !std::isfinite(q.sigma))
      throw InputError(fmt::format(
          "joint fit: mu(I) point '{}' (I = {}, mu = {}, sigma = {}): needs I > 0, mu finite, sigma > 0",
          q.source, q.I, q.mu, q.sigma));
  if (!d.brackets.empty())
    calibration::fit_threshold(d.brackets, threshold_model(m), {d.sigma_deg});  // its checks
  const auto have = present_sets(d);
  bool any = false;
  for (int s = 0; s < kJointSets; ++s) any = any || (use[s] && have[s]);
  if (!any)
    throw InputError(
        "joint fit: no data set to fit (uniform_shear, bulk_creep and incline all empty or left out)");
}

JointFit fit_in(Context& c, Use use_in) {
  const JointModel m = c.model;
  const auto have = present_sets(c.data);
  Use use{};
  for (int s = 0; s < kJointSets; ++s) use[s] = use_in[s] && have[s];
  JointFit f;
  f.model = m;
  f.names = joint_parameter_names(m);
  f.fitted_sets = use;
  const int np = np_of(m);
  Vec theta = Eigen::Map<const Vec>(c.options.start.data(), np);
  std::vector<bool> free(static_cast<std::size_t>(np), false);
  f.held.assign(static_cast<std::size_t>(np), false);
  f.why_held.assign(static_cast<std::size_t>(np), "");
  for (int s = 0; s < kJointSets; ++s)
    if (use[s]) {
      const auto d = depends(m, static_cast<JointSet>(s), c.any_below());
      for (int j = 0; j < np; ++j)
        free[static_cast<std::size_t>(j)] =
            free[static_cast<std::size_t>(j)] || d[static_cast<std::size_t>(j)];
    }
  for (int j = 0; j < np; ++j)
    if (!free[static_cast<std::size_t>(j)])
      f.why_held[static_cast<std::size_t>(j)] = "no fitted set depends on it";
  for (std::size_t j = 0; j < c.options.fixed.size(); ++j)
    if (c.options.fixed[j]) free[j] = false, f.why_held[j] = "held by the caller";
  // Stage 1: the bulk's nuisances alone at the start law (each run's edge and bulk rates), so
  // that the law's fit starts where every run is already fitted.
  if (use[1]) {
    const Problem nuis(c, {false, true, false}, std::vector<bool>(static_cast<std::size_t>(np), false),
                       theta);
    solve(nuis, c.options);
  }
  Solved s;
  Mat cov;
  for (;;) {
    const Problem pr(c, use, free, theta);
    s = solve(pr, c.options);
    theta = pr.theta(s.p);
    const auto nf = static_cast<Eigen::Index>(pr.free_idx().size());
    // The information: J^T J of the least-squares rows (the brackets' rows replaced by their
    // exact -ln L Hessian), over every free parameter; the law's block of its inverse.
    Mat Jn = s.J;
    if (use[2]) Jn.bottomRows(static_cast<Eigen::Index>(c.data.brackets.size())).setZero();
    Mat H = Jn.transpose() * Jn;
    H.topLeftCorner(nf, nf) += pr.bracket_hessian(s.p);
    cov = law_covariance(H, nf);
    // Not determined: no information, or a ln error above the threshold: hold the worst, refit.
    int worst = -1;
    double worst_err = c.options.undetermined_ln_error;
    for (Eigen::Index i = 0; i < nf; ++i) {
      const double e = std::sqrt(cov(i, i));
      if (!std::isfinite(e)) {
        if (!std::isinf(worst_err) || worst < 0 || H(i, i) < H(worst, worst)) worst = static_cast<int>(i);
        worst_err = std::numeric_limits<double>::infinity();
      } else if (e > worst_err) {
        worst = static_cast<int>(i), worst_err = e;
      }
    }
    f.parameters = static_cast<int>(pr.n_params());
    if (worst < 0) {
      f.value = theta, f.error = Vec::Constant(np, kNaN), f.correlation = Mat::Constant(np, np, kNaN);
      for (Eigen::Index i = 0; i < nf; ++i) {
        const int a = pr.free_idx()[static_cast<std::size_t>(i)];
        f.error[a] = theta[a] * std::sqrt(cov(i, i));
        for (Eigen::Index j = 0; j < nf; ++j)
          f.correlation(a, pr.free_idx()[static_cast<std::size_t>(j)]) =
              cov(i, j) / std::sqrt(cov(i, i) * cov(j, j));
      }
      break;
    }
    const int a = pr.free_idx()[static_cast<std::size_t>(worst)];
    free[static_cast<std::size_t>(a)] = false;
    theta[a] = c.options.start[static_cast<std::size_t>(a)];
    f.why_held[static_cast<std::size_t>(a)] =
        std::isfinite(worst_err)
            ? fmt::format("not determined by the fitted sets: error in ln {:.3g} > {:.3g}", worst_err,
                          c.options.undetermined_ln_error)
            : "not determined by the fitted sets: no information";
  }
  for (int j = 0; j < np; ++j) f.held[static_cast<std::size_t>(j)] = !free[static_cast<std::size_t>(j)];
  f.converged = s.converged, f.iterations = s.iterations, f.message = s.message;
  f.chi2 = s.r.squaredNorm();
  f.points = static_cast<int>(s.r.size());
  f.dof = f.points - f.parameters;
  std::size_t row = 0;
  for (int k = 0; k < kJointSets; ++k) {
    const auto set = static_cast<JointSet>(k);
    if (use[k]) {
      f.sets[k] = set_from_residuals(c, set, s.r, row, theta);
      continue;
    }
    f.sets[k].set = set;
    if (!have[k]) continue;
    // A set not fitted is predicted: evaluated with the fitted law, the bulk's nuisances refitted.
    Use only{};
    only[k] = true;
    const Problem pr(c, only, std::vector<bool>(static_cast<std::size_t>(np), false), theta);
    const Solved e = solve(pr, c.options);
    std::size_t r0 = 0;
    f.sets[k] = set_from_residuals(c, set, e.r, r0, theta);
    f.sets[k].fitted = false;
    f.sets[k].converged = e.converged;
  }
  return f;
}
}  // namespace

const char* joint_set_name(JointSet s) {
  switch (s) {
    case JointSet::UniformShear: return "uniform_shear";
    case JointSet::BulkCreep: return "bulk_creep";
    case JointSet::Incline: return "incline";
  }
  return "";
}

std::vector<std::string> joint_parameter_names(JointModel m) {
  return m == JointModel::Gradient ? std::vector<std::string>{"mu_c", "b", "alpha", "nu"}
                                   : std::vector<std::string>{"mu_s", "b", "A"};
}

JointFit fit_joint(const JointData& data, JointModel model, const JointOptions& options, Use use) {
  validate(data, model, options, use);
  Context c(data, model, options);
  return fit_in(c, use);
}

JointCalibration calibrate_joint(const JointData& data, JointModel model, const JointOptions& options) {
  validate(data, model, options, {true, true, true});
  const auto have = present_sets(data);
  if (std::count(have.begin(), have.end(), true) < 2)
    throw InputError(
        "joint fit: leave-one-out needs at least two data sets (uniform_shear, bulk_creep, incline)");
  Context c(data, model, options);
  JointCalibration out;
  out.joint = fit_in(c, {true, true, true});
  for (int k = 0; k < kJointSets; ++k) {
    if (!have[k]) continue;
    LeaveOneOutRow row;
    row.held_out = static_cast<JointSet>(k);
    Use without{true, true, true}, alone{};
    without[k] = false, alone[k] = true;
    row.without = fit_in(c, without);
    row.misfit = row.without.sets[k];
    row.alone_fit = fit_in(c, alone);
    row.alone = row.alone_fit.sets[k];
    out.leave_one_out.push_back(std::move(row));
  }
  auto free_law = [](const JointFit& f) {
    return static_cast<int>(std::count(f.held.begin(), f.held.end(), false));
  };
  for (auto& row : out.leave_one_out) {
    row.consistency = out.joint.chi2 - row.without.chi2 - row.alone_fit.chi2;
    row.consistency_dof = free_law(row.without) + free_law(row.alone_fit) - free_law(out.joint);
    row.others_consistency = row.without.chi2;
    row.others_consistency_dof = -free_law(row.without);
    for (const auto& other : out.leave_one_out)
      if (other.held_out != row.held_out) {
        row.others_consistency -= other.alone_fit.chi2;
        row.others_consistency_dof += free_law(other.alone_fit);
      }
  }
  return out;
}

detail::JointJacobianCheck detail::joint_jacobian_check(const JointData& data, JointModel model,
                                                        const JointOptions& options) {
  validate(data, model, options, {true, true, true});
  Context c(data, model, options);
  const auto have = present_sets(data);
  const Problem pr(c, have, std::vector<bool>(static_cast<std::size_t>(np_of(model)), true),
                   Eigen::Map<const Vec>(options.start.data(), np_of(model)));
  const Vec p = pr.p0();
  JointJacobianCheck out;
  pr.jacobian(p, out.block);
  calibration::LeastSquaresProblem lp;
  lp.n_params = pr.n_params(), lp.n_residuals = pr.n_rows();
  lp.residual = [&](const Vec& q, Vec& r) { pr.residual(q, r); };
  out.numerical = calibration::numerical_jacobian(lp, p);
  return out;
}

}  // namespace nlrheo
