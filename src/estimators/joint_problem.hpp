#pragma once
// The joint calibration's problem (joint_fit.cpp; include/nlrheo/estimators/joint_fit.hpp): the
// bulk models shared by the fits of one calibration, and one fit's parameter vector, residual
// and block Jacobian. Private to nlrheo_estimators.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/estimators/bulk_creep_model.hpp"
#include "nlrheo/estimators/bulk_law.hpp"
#include "nlrheo/estimators/joint_fit.hpp"

namespace nlrheo::joint_internal {
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kBracketStep = 1e-5;  // ln-parameter step of the closed-form threshold's differences
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using Use = std::array<bool, kJointSets>;

inline int np_of(JointModel m) { return m == JointModel::Gradient ? 4 : 3; }
inline int nu_index(JointModel m) { return m == JointModel::Gradient ? 3 : 2; }  // the non-local parameter
inline PowerLaw law_of(JointModel m, const Vec& t) {
  return m == JointModel::Gradient ? PowerLaw{t[0], t[1], t[2]} : PowerLaw{t[0], t[1], 1.0};
}
inline calibration::ThresholdModel threshold_model(JointModel m) {
  return m == JointModel::Gradient ? calibration::ThresholdModel::Gradient : calibration::ThresholdModel::Ngf;
}
inline double step_of(double p) {
  return std::cbrt(std::numeric_limits<double>::epsilon()) * (std::fabs(p) + 1);
}

/// Which law parameters a set depends on (structurally): gradient (mu_c, b, alpha, nu), ngf
/// (mu_s, b, A). An above-yield bulk run does not depend on mu_c (its bulk rate is free).
inline std::vector<bool> depends(JointModel m, JointSet s, bool any_below) {
  const bool g = m == JointModel::Gradient;
  switch (s) {
    case JointSet::UniformShear:
      return g ? std::vector<bool>{true, true, true, false} : std::vector<bool>{true, true, false};
    case JointSet::BulkCreep:
      return g ? std::vector<bool>{any_below, true, true, true} : std::vector<bool>{any_below, true, true};
    case JointSet::Incline:
      return g ? std::vector<bool>{true, false, false, true} : std::vector<bool>{true, false, true};
  }
  return {};
}

/// The bulk models and their nuisances, shared by the fits of one calibration (warm starts).
struct Context {
  const JointData& data;
  JointModel model;
  const JointOptions& options;
  std::vector<BulkCreepModel> bulk;
  std::vector<bool> above;
  std::vector<Vec> nuisance;  ///< per run: (ln I_lo, ln I_hi[, ln I_b]), the last fit's

  Context(const JointData& d, JointModel m, const JointOptions& o) : data(d), model(m), options(o) {
    const BulkLaw& law = m == JointModel::Gradient ? gradient_bulk_law() : ngf_bulk_law();
    for (const auto& p : d.creep_profiles) {
      BulkCreepModel b = [&] {
        try {
          return BulkCreepModel(p, o.bulk, law);
        } catch (const InputError& e) {
          throw InputError(fmt::format("joint fit: bulk_creep profile '{}': {}", p.source, e.what()));
        }
      }();
      if (!b.weighted())
        throw InputError(fmt::format(
            "joint fit: bulk_creep profile '{}': its windows have no errors (no averaging blocks, no u_err): "
            "a joint chi2 needs them",
            p.source));
      const bool up = b.mu_b() > o.start[0];
      const Vec x = b.start(o.start[static_cast<std::size_t>(nu_index(m))], up);
      if (b.size() <= static_cast<std::size_t>(x.size()))
        throw InputError(fmt::format("joint fit: bulk_creep profile '{}': {} windows for {} parameters",
                                     p.source, b.size(), x.size()));
      above.push_back(up);
      nuisance.push_back(x.tail(x.size() - 1));
      bulk.push_back(std::move(b));
    }
  }
  bool any_below() const { return std::find(above.begin(), above.end(), false) != above.end(); }
};

/// One fit's parameter vector: the free law parameters (ln) first, then the nuisances of the
/// bulk runs when the bulk is fitted; residual rows: mu(I) points, bulk windows, brackets.
class Problem {
 public:
  Problem(Context& c, Use fit, std::vector<bool> free, Vec theta_fixed)
      : c_(c), fit_(fit), free_(std::move(free)), theta_fixed_(std::move(theta_fixed)) {
    for (int j = 0; j < np_of(c.model); ++j)
      if (free_[static_cast<std::size_t>(j)]) free_idx_.push_back(j);
    std::size_t off = free_idx_.size(), row = 0;
    if (fit_[0]) row += c.data.mu_points.size();
    if (fit_[1])
      for (std::size_t k = 0; k < c.bulk.size(); ++k) {
        nuis_off_.push_back(off), off += static_cast<std::size_t>(c.nuisance[k].size());
        row_off_.push_back(row), row += c.bulk[k].size();
      }
    br_row_ = row;
    if (fit_[2]) row += c.data.brackets.size();
    n_params_ = off, n_rows_ = row;
  }
  std::size_t n_params() const { return n_params_; }
  std::size_t n_rows() const { return n_rows_; }
  const std::vector<int>& free_idx() const { return free_idx_; }

  Vec p0() const {
    Vec p(static_cast<Eigen::Index>(n_params_));
    for (std::size_t i = 0; i < free_idx_.size(); ++i)
      p[static_cast<Eigen::Index>(i)] = std::log(theta_fixed_[free_idx_[i]]);
    if (fit_[1])
      for (std::size_t k = 0; k < c_.bulk.size(); ++k)
        p.segment(off(k), c_.nuisance[k].size()) = c_.nuisance[k];
    return p;
  }
  Vec theta(const Vec& p) const {
    Vec t = theta_fixed_;
    for (std::size_t i = 0; i < free_idx_.size(); ++i)
      t[free_idx_[i]] = std::exp(p[static_cast<Eigen::Index>(i)]);
    return t;
  }
  void store_nuisances(const Vec& p) const {
    if (fit_[1])
      for (std::size_t k = 0; k < c_.bulk.size(); ++k)
        c_.nuisance[k] = p.segment(off(k), c_.nuisance[k].size());
  }

  void residual(const Vec& p, Vec& r) const {
    const Vec t = theta(p);
    r.resize(static_cast<Eigen::Index>(n_rows_));
    if (fit_[0]) r.head(static_cast<Eigen::Index>(c_.data.mu_points.size())) = mu_residuals(t);
    if (fit_[1])
      for (std::size_t k = 0; k < c_.bulk.size(); ++k) {
        Vec rk;
        run_residual(k, t, p.segment(off(k), c_.nuisance[k].size()), rk);
        r.segment(static_cast<Eigen::Index>(row_off_[k]), rk.size()) = rk;
      }
    if (fit_[2]) r.tail(static_cast<Eigen::Index>(c_.data.brackets.size())) = bracket_residuals(t);
  }

  /// The block Jacobian (see joint_fit.hpp).
  void jacobian(const Vec& p, Mat& J) const {
    J.setZero(static_cast<Eigen::Index>(n_rows_), static_cast<Eigen::Index>(n_params_));
    const Vec t = theta(p);
    const auto nf = static_cast<Eigen::Index>(free_idx_.size());
    if (fit_[0]) {
      const bool g = c_.model == JointModel::Gradient;
      for (std::size_t i = 0; i < c_.data.mu_points.size(); ++i) {
        const auto& q = c_.data.mu_points[i];
        const double alpha = g ? t[2] : 1.0, bIa = t[1] * std::pow(q.I, alpha);
        const double d[] = {t[0], bIa, bIa * std::log(q.I) * alpha, 0.0};  // d/d ln(mu_c, b, alpha, nu)
        for (Eigen::Index j = 0; j < nf; ++j) {
          const int a = free_idx_[static_cast<std::size_t>(j)];
          J(static_cast<Eigen::Index>(i), j) = (g || a < 2 ? d[a] : 0.0) / q.sigma;
        }
      }
    }
    if (fit_[2])
      for (Eigen::Index j = 0; j < nf; ++j) {
        Vec pp = p, pm = p;
        pp[j] += kBracketStep, pm[j] -= kBracketStep;
        J.block(static_cast<Eigen::Index>(br_row_), j, static_cast<Eigen::Index>(c_.data.brackets.size()),
                1) = (bracket_residuals(theta(pp)) - bracket_residuals(theta(pm))) / (2 * kBracketStep);
      }
    if (!fit_[1]) return;
    for (std::size_t k = 0; k < c_.bulk.size(); ++k) {
      const auto rows = static_cast<Eigen::Index>(c_.bulk[k].size()),
                 r0 = static_cast<Eigen::Index>(row_off_[k]);
      const Vec xk = p.segment(off(k), c_.nuisance[k].size());
      Vec base;
      auto column = [&](const Vec& tp, const Vec& xp, const Vec& tm, const Vec& xm, double h) -> Vec {
        Vec rp, rm;
        run_residual(k, tp, xp, rp);
        run_residual(k, tm, xm, rm);
        if (rp.allFinite() && rm.allFinite()) return (rp - rm) / (2 * h);
        if (base.size() == 0) run_residual(k, t, xk, base);
        if (rp.allFinite() && base.allFinite()) return (rp - base) / h;  // one-sided where a solve fails
        if (rm.allFinite() && base.allFinite()) return (base - rm) / h;
        return Vec::Zero(rows);
      };
      for (Eigen::Index j = 0; j < nf; ++j) {
        const int a = free_idx_[static_cast<std::size_t>(j)];
        if (a == 0 && c_.above[k]) continue;  // mu_c does not enter an above-yield run
        const double h = step_of(p[j]);
        Vec tp = t, tm = t;
        tp[a] = std::exp(p[j] + h), tm[a] = std::exp(p[j] - h);
        J.block(r0, j, rows, 1) = column(tp, xk, tm, xk, h);
      }
      for (Eigen::Index i = 0; i < xk.size(); ++i) {
        const double h = step_of(xk[i]);
        Vec xp = xk, xm = xk;
        xp[i] += h, xm[i] -= h;
        J.block(r0, off(k) + i, rows, 1) = column(t, xp, t, xm, h);
      }
    }
  }

  /// The Hessian of the brackets' -ln L in the free ln parameters (central second differences of
  /// the closed form): the brackets' exact share of the information.
  Mat bracket_hessian(const Vec& p) const {
    const auto nf = static_cast<Eigen::Index>(free_idx_.size());
    Mat H = Mat::Zero(nf, nf);
    if (!fit_[2]) return H;
    auto f = [&](Eigen::Index i, double di, Eigen::Index j, double dj) {
      Vec q = p;
      q[i] += di, q[j] += dj;
      return bracket_nll(theta(q));
    };
    const double h = 1e-4, f0 = bracket_nll(theta(p));
    for (Eigen::Index i = 0; i < nf; ++i)
      for (Eigen::Index j = i; j < nf; ++j) {
        H(i, j) = i == j ? (f(i, h, i, 0) - 2 * f0 + f(i, -h, i, 0)) / (h * h)
                         : (f(i, h, j, h) - f(i, h, j, -h) - f(i, -h, j, h) + f(i, -h, j, -h)) / (4 * h * h);
        H(j, i) = H(i, j);
      }
    return H;
  }

  Vec mu_residuals(const Vec& t) const {
    const PowerLaw l = law_of(c_.model, t);
    Vec r(static_cast<Eigen::Index>(c_.data.mu_points.size()));
    for (std::size_t i = 0; i < c_.data.mu_points.size(); ++i) {
      const auto& q = c_.data.mu_points[i];
      r[static_cast<Eigen::Index>(i)] = (l.mu_c + l.b * std::pow(q.I, l.alpha) - q.mu) / q.sigma;
    }
    return r;
  }
  std::array<double, 2> threshold_params(const Vec& t) const { return {t[0], t[nu_index(c_.model)]}; }
  /// Signed deviance residuals: sign(f - middle) sqrt(2 (ln L_sat - ln L)) per bracket.
  Vec bracket_residuals(const Vec& t) const {
    const auto& br = c_.data.brackets;
    Vec r(static_cast<Eigen::Index>(br.size()));
    for (std::size_t k = 0; k < br.size(); ++k) {
      const double f =
          calibration::threshold_theta_stop(threshold_model(c_.model), threshold_params(t), br[k].h);
      const double d = 2 * (calibration::bracket_saturated_log_likelihood(br[k], c_.data.sigma_deg) -
                            calibration::bracket_log_likelihood(br[k], f, c_.data.sigma_deg));
      const bool two = !std::isnan(br[k].theta_stopped) && !std::isnan(br[k].theta_flowing);
      const double sign = !two || f >= 0.5 * (br[k].theta_stopped + br[k].theta_flowing) ? 1.0 : -1.0;
      r[static_cast<Eigen::Index>(k)] = std::isfinite(d) ? sign * std::sqrt(std::max(0.0, d)) : kNaN;
    }
    return r;
  }
  double bracket_nll(const Vec& t) const {
    double s = 0;
    for (const auto& b : c_.data.brackets)
      s -= calibration::bracket_log_likelihood(
          b, calibration::threshold_theta_stop(threshold_model(c_.model), threshold_params(t), b.h),
          c_.data.sigma_deg);
    return s;
  }
  void run_residual(std::size_t k, const Vec& t, const Vec& nuis, Vec& r) const {
    Vec x(nuis.size() + 1);
    x[0] = std::log(t[nu_index(c_.model)]);
    x.tail(nuis.size()) = nuis;
    c_.bulk[k].residuals(law_of(c_.model, t), x, r);
  }

 private:
  Eigen::Index off(std::size_t k) const { return static_cast<Eigen::Index>(nuis_off_[k]); }
  Context& c_;
  Use fit_;
  std::vector<bool> free_;
  Vec theta_fixed_;
  std::vector<int> free_idx_;
  std::vector<std::size_t> nuis_off_, row_off_;
  std::size_t br_row_ = 0, n_params_ = 0, n_rows_ = 0;
};

}  // namespace nlrheo::joint_internal
