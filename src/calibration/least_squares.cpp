#include "nlrheo/calibration/least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>

#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Eigen's allFinite() (x - x == x - x for every entry) as a test of the exponent bits, which
/// the compiler vectorises: the same answer (a double is non-finite exactly when its exponent
/// field is all ones), at a fraction of the cost on the fit's hot path.
template <class M>
bool all_finite(const M& x) {
  constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
  const double* a = x.data();
  std::uint64_t bad = 0;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    std::uint64_t bits;
    std::memcpy(&bits, a + k, sizeof bits);
    bad |= static_cast<std::uint64_t>((bits & kExponent) == kExponent);
  }
  return bad == 0;
}

bool eval_residual(const LeastSquaresProblem& pr, const Eigen::VectorXd& p, Eigen::VectorXd& r) {
  r.setZero(static_cast<Eigen::Index>(pr.n_residuals));
  pr.residual(p, r);
  return r.size() == static_cast<Eigen::Index>(pr.n_residuals) && all_finite(r);
}

void eval_jacobian(const LeastSquaresProblem& pr, const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
  if (pr.jacobian) {
    J.setZero(static_cast<Eigen::Index>(pr.n_residuals), static_cast<Eigen::Index>(pr.n_params));
    pr.jacobian(p, J);
  } else {
    J = numerical_jacobian(pr, p);
  }
}

double scaled_gradient(const Eigen::MatrixXd& J, const Eigen::VectorXd& r) {
  const double rn = r.norm();
  if (rn == 0) return 0;
  double g = 0;
  for (Eigen::Index j = 0; j < J.cols(); ++j) {
    const double cn = J.col(j).norm();
    if (cn == 0) continue;
    g = std::max(g, std::abs(J.col(j).dot(r)) / (cn * rn));
  }
  return g;
}

/// Solves min |J d + r|^2 + lambda |D d|^2 by column-pivoted QR of [J; sqrt(lambda) D] (of J
/// alone for lambda = 0). A fit asks for a dozen or more steps of the same size: the matrices
/// and decompositions are kept between calls, so Eigen's compute() reuses their storage. The
/// arithmetic is that of a fresh `A.colPivHouseholderQr().solve(b)`, without its allocations.
class DampedStep {
 public:
  const Eigen::VectorXd& operator()(const Eigen::MatrixXd& J, const Eigen::VectorXd& r,
                                    const Eigen::VectorXd& D, double lambda) {
    const Eigen::Index m = J.rows(), n = J.cols();
    if (lambda == 0) {
      b_ = -r;
      qr_gn_.compute(J);
      d_ = qr_gn_.solve(b_);
      return d_;
    }
    A_.resize(m + n, n);
    A_.topRows(m) = J;
    A_.bottomRows(n) = (std::sqrt(lambda) * D).asDiagonal();
    b_.setZero(m + n);
    b_.head(m) = -r;
    qr_.compute(A_);
    d_ = qr_.solve(b_);
    return d_;
  }

 private:
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_, d_;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr_, qr_gn_;
};

// p + d == p bit for bit (the step is below half an ulp in every component).
bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

// Covariance (J^T J)^-1 = V S^-2 V^T (scaled by chi2 / dof on request), its errors and the
// condition number, into res.
void covariance(const Eigen::MatrixXd& J, Eigen::Index n, double chi2, bool scale_by_residual,
                LeastSquaresResult& res) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const double smax = s.size() ? s[0] : 0, smin = s.size() ? s[s.size() - 1] : 0;
  const double rank_tol =
      std::numeric_limits<double>::epsilon() * static_cast<double>(std::max(J.rows(), J.cols())) * smax;
  if (!all_finite(J) || !std::isfinite(smax) || smin <= rank_tol) {  // numerically rank deficient
    res.condition_number = kInf;
    res.covariance = Eigen::MatrixXd::Constant(n, n, kInf);
  } else {
    res.condition_number = (smax / smin) * (smax / smin);
    const Eigen::MatrixXd V = svd.matrixV();
    res.covariance = V * s.array().square().inverse().matrix().asDiagonal() * V.transpose();
  }
  if (scale_by_residual) {
    if (res.dof > 0) res.covariance *= chi2 / res.dof;
    else res.covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  res.errors = res.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  for (Eigen::Index j = 0; j < n; ++j)
    if (std::isnan(res.covariance(j, j))) res.errors[j] = res.covariance(j, j);
}

}  // namespace

Eigen::MatrixXd numerical_jacobian(const LeastSquaresProblem& pr, const Eigen::VectorXd& p) {
  const auto m = static_cast<Eigen::Index>(pr.n_residuals);
  const auto n = static_cast<Eigen::Index>(pr.n_params);
  Eigen::MatrixXd J(m, n);
  Eigen::VectorXd rp(m), rm(m);
  const double h0 = std::cbrt(std::numeric_limits<double>::epsilon());
  for (Eigen::Index j = 0; j < n; ++j) {
    const double h = h0 * (std::abs(p[j]) + 1.0);
    Eigen::VectorXd q = p;
    q[j] = p[j] + h;
    const double hp = q[j] - p[j];
    rp.setZero();
    pr.residual(q, rp);
    q[j] = p[j] - h;
    const double hm = p[j] - q[j];
    rm.setZero();
    pr.residual(q, rm);
    J.col(j) = (rp - rm) / (hp + hm);
  }
  return J;
}

LeastSquaresResult solve_least_squares(const LeastSquaresProblem& pr, Eigen::VectorXd p,
                                       const LeastSquaresOptions& opt, bool scale_by_residual) {
  if (!pr.residual) throw InputError("least squares: residual function is empty");
  if (pr.n_params == 0) throw InputError("least squares: n_params = 0: must be >= 1");
  if (pr.n_residuals < pr.n_params) {
    std::ostringstream os;
    os << "least squares: n_residuals = " << pr.n_residuals << ": must be >= n_params = " << pr.n_params;
    throw InputError(os.str());
  }
  if (p.size() != static_cast<Eigen::Index>(pr.n_params)) {
    std::ostringstream os;
    os << "least squares: p0 has " << p.size() << " entries: must equal n_params = " << pr.n_params;
    throw InputError(os.str());
  }
  if (opt.max_iterations < 0) throw InputError("least squares: max_iterations < 0: must be >= 0");

  LeastSquaresResult res;
  res.dof = static_cast<int>(pr.n_residuals - pr.n_params);
  const auto n = static_cast<Eigen::Index>(pr.n_params);

  Eigen::VectorXd r, r_new;
  Eigen::MatrixXd J;
  if (!all_finite(p) || !eval_residual(pr, p, r)) {
    res.params = p;
    res.chi2 = kInf;
    res.covariance = Eigen::MatrixXd::Constant(n, n, kInf);
    res.errors = Eigen::VectorXd::Constant(n, kInf);
    res.condition_number = kInf;
    res.message = "non-finite residuals at the initial point";
    return res;
  }
  double chi2 = r.squaredNorm();
  eval_jacobian(pr, p, J);
  Eigen::VectorXd D = J.colwise().norm().transpose();
  for (Eigen::Index j = 0; j < n; ++j)
    if (D[j] == 0) D[j] = 1;
  double lambda = opt.initial_lambda;
  double nu = 2;
  DampedStep damped_step;
  Eigen::VectorXd p_new(n);
  bool converged = false;
  std::string why;
  int it = 0;

  for (;;) {
    if (chi2 <= opt.chi2_floor) {
      converged = true;
      why = chi2 == 0 ? "zero residual" : "chi2 at the exact-fit floor";
      break;
    }
    if (!all_finite(J)) {
      why = "non-finite Jacobian";
      break;
    }
    const double g = scaled_gradient(J, r);
    if (g <= opt.gradient_tol) {
      converged = true;
      why = "gradient below tolerance";
      break;
    }
    if (it >= opt.max_iterations) {
      why = "iteration limit reached";
      break;
    }
    ++it;
    for (Eigen::Index j = 0; j < n; ++j) D[j] = std::max(D[j], J.col(j).norm());

    bool accepted = false, done = false;
    while (!accepted) {
      const Eigen::VectorXd& d = damped_step(J, r, D, lambda);
      p_new = p + d;
      const double pred = chi2 - (r + J * d).squaredNorm();
      // At p_new == p (bit for bit) chi2_new would be chi2 and the step rejected: not evaluated.
      double chi2_new = kInf;
      if (all_finite(d) && all_finite(p_new) && !same_bits(p_new, p) && eval_residual(pr, p_new, r_new))
        chi2_new = r_new.squaredNorm();
      if (chi2_new < chi2 && pred > 0) {
        const double rho = (chi2 - chi2_new) / pred;
        const double actual = chi2 - chi2_new;
        const double step_small = d.norm() <= opt.step_tol * (p.norm() + opt.step_tol);
        const bool red_small = actual <= opt.reduction_tol * chi2 && pred <= opt.reduction_tol * chi2;
        p.swap(p_new);
        r.swap(r_new);
        chi2 = chi2_new;
        eval_jacobian(pr, p, J);
        lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
        nu = 2;
        accepted = true;
        if (step_small) {
          converged = true;
          why = "step below tolerance";
          done = true;
        } else if (red_small) {
          converged = true;
          why = "chi2 reduction below tolerance";
          done = true;
        }
      } else {
        lambda *= nu;
        nu *= 2;
        if (lambda > opt.max_lambda || d.norm() <= 1e-3 * opt.step_tol * (p.norm() + 1e-300)) {
          // No damped step improves chi2: either the minimum is resolved to rounding, or we are
          // stuck. The undamped Gauss-Newton step tells which.
          const Eigen::VectorXd& gn = damped_step(J, r, D, 0.0);
          const bool tiny_step = gn.norm() <= opt.stall_step_tol * (p.norm() + opt.stall_step_tol);
          const bool orthogonal = (J * gn).norm() <= opt.stall_projection_tol * r.norm();
          if (all_finite(gn) && (tiny_step || orthogonal)) {
            converged = true;
            why = "minimum resolved to rounding (no further decrease possible)";
          } else {
            why = "stalled: no step decreases chi2, Gauss-Newton step not small";
          }
          done = true;
          break;
        }
      }
    }
    if (done) break;
  }

  res.params = p;
  res.residuals = r;
  res.chi2 = chi2;
  res.iterations = it;
  res.converged = converged;
  res.jacobian = J;

  if (!opt.covariance) {
    res.condition_number = std::numeric_limits<double>::quiet_NaN();
    res.covariance = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
    res.errors = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  } else {
    covariance(J, n, chi2, scale_by_residual, res);
  }

  std::ostringstream os;
  os << (converged ? "converged: " : "not converged: ") << why << " after " << it
     << " iterations, chi2 = " << chi2;
  if (scale_by_residual && res.dof == 0) os << "; dof = 0, errors undefined";
  res.message = os.str();
  return res;
}

}  // namespace nlrheo::calibration
