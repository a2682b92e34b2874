#include "nlrheo/calibration/profile_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <sstream>

#include "sinh_shape_cache.hpp"
#include "validate.hpp"

namespace nlrheo::calibration {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::string kFn = "fit_sinh_profile";

/// c coth(c), c > 0.
double c_coth(double c) { return c * (1.0 + std::exp(-2.0 * c)) / (-std::expm1(-2.0 * c)); }

using internal::ShapeCache;

/// Linear-interpolation weights of u at z_star on sorted, distinct z (indices into z_sorted).
struct Interp {
  std::size_t i0, i1;
  double w0, w1;
  bool extrapolated;
};

Interp interpolation(const std::vector<double>& zs, double z_star, const char* which) {
  const std::size_t n = zs.size();
  const double tol = 1e-12 * std::max(std::abs(z_star), 1.0);
  std::size_t i;
  bool extra = false;
  if (z_star < zs.front() - tol) {
    i = 0;
    extra = true;
  } else if (z_star > zs.back() + tol) {
    i = n - 2;
    extra = true;
  } else {
    i = static_cast<std::size_t>(std::upper_bound(zs.begin(), zs.end(), z_star) - zs.begin());
    i = std::clamp<std::size_t>(i == 0 ? 0 : i - 1, 0, n - 2);
  }
  const double h = zs[i + 1] - zs[i];
  if (extra) {
    const double dist = z_star < zs.front() ? zs.front() - z_star : z_star - zs.back();
    if (dist > h * (1 + 1e-9)) {
      std::ostringstream os;
      os << "z spans [" << zs.front() << ", " << zs.back() << "]: " << which << " = " << z_star << " lies "
         << dist << " outside, more than one point spacing (" << h
         << "); u there cannot be read off the profile";
      internal::fail(kFn, os.str());
    }
  }
  const double t = (z_star - zs[i]) / h;
  Interp in{i, i + 1, 1.0 - t, t, extra};
  if (std::abs(z_star - zs[i]) <= tol) in = {i, i + 1, 1.0, 0.0, false};
  if (std::abs(z_star - zs[i + 1]) <= tol) in = {i, i + 1, 0.0, 1.0, false};
  return in;
}

// gd (dimensionless) in closed form at fixed S: the model is linear in it. x/1 = x exactly, so
// skipping the division by unit sigmas changes no bit.
double closed_form_g(const std::vector<double>& zeta, const std::vector<double>& v,
                     const std::vector<double>& sig, double ve, const std::vector<double>& S,
                     double* chi2 = nullptr) {
  double xx = 0, xy = 0, yy = 0;
  for (std::size_t j = 0; j < zeta.size(); ++j) {
    double x = zeta[j] - S[j], y = v[j] - ve * S[j];
    if (sig[j] != 1.0) x /= sig[j], y /= sig[j];
    xx += x * x;
    xy += x * y;
    yy += y * y;
  }
  const double g = xx > 0 ? xy / xx : 0.0;
  if (chi2) *chi2 = std::max(yy - g * xy, 0.0);
  return g;
}

}  // namespace

// The table of S(zeta_j; q_i) depends on the heights alone: a workspace that saw the same
// heights keeps it (a sweep fits profiles sampled at the same heights row after row). It is
// stored q fastest, at [j * n_scan + i], so that the unweighted scan runs over all q at once:
// 120 independent sums, each in closed_form_g's order (j ascending), which the compiler can
// vectorise without reassociating any of them.
void detail::scan_start(const std::vector<double>& zeta, const std::vector<double>& v,
                        const std::vector<double>& sig, double ve, double q_lo, double q_hi,
                        SinhFitWorkspace* ws, double* best_q, double* best_g) {
  constexpr std::size_t n_scan = 120;
  const std::size_t nF = zeta.size();
  auto q_at = [&](std::size_t i) {
    return q_lo + (q_hi - q_lo) * static_cast<int>(i) / static_cast<int>(n_scan - 1);
  };
  std::vector<double> local_table;
  std::vector<double>* table = ws ? &ws->scan_table_ : &local_table;
  if (!ws || ws->scan_zeta_ != zeta) {
    table->resize(n_scan * nF);
    for (std::size_t i = 0; i < n_scan; ++i) {
      const double c = std::exp(-q_at(i));
      for (std::size_t j = 0; j < nF; ++j) (*table)[j * n_scan + i] = detail::sinh_ratio(zeta[j] * c, c);
    }
    if (ws) ws->scan_zeta_ = zeta, ws->scan_xx_.clear(), ws->scan_x_.clear();
  }
  const double* T = table->data();
  const bool unit = std::all_of(sig.begin(), sig.end(), [](double s) { return s == 1.0; });
  std::array<double, n_scan> chi2{}, g{};
  if (unit) {
    // x = zeta - S and sum x^2 are data-free too: kept with the table.
    std::vector<double> local_x, local_xx;
    std::vector<double>* X = ws ? &ws->scan_x_ : &local_x;
    std::vector<double>* sum_xx = ws ? &ws->scan_xx_ : &local_xx;
    if (sum_xx->size() != n_scan) {
      X->resize(n_scan * nF);
      for (std::size_t k = 0; k < n_scan * nF; ++k) (*X)[k] = zeta[k / n_scan] - T[k];
      sum_xx->assign(n_scan, 0.0);
      for (std::size_t i = 0; i < n_scan; ++i) {
        double xx = 0;
        for (std::size_t j = 0; j < nF; ++j) xx += (*X)[j * n_scan + i] * (*X)[j * n_scan + i];
        (*sum_xx)[i] = xx;
      }
    }
    // Blocks of 8 q's, their sums held in registers over all points.
    constexpr std::size_t kBlock = 8;
    static_assert(n_scan % kBlock == 0);
    std::array<double, n_scan> xy{}, yy{};
    for (std::size_t i0 = 0; i0 < n_scan; i0 += kBlock) {
      std::array<double, kBlock> bxy{}, byy{};
      for (std::size_t j = 0; j < nF; ++j) {
        const double vj = v[j];
        const double* Sj = T + j * n_scan + i0;
        const double* Xj = X->data() + j * n_scan + i0;
        for (std::size_t b = 0; b < kBlock; ++b) {
          const double y = vj - ve * Sj[b];
          bxy[b] += Xj[b] * y;
          byy[b] += y * y;
        }
      }
      std::copy(bxy.begin(), bxy.end(), xy.begin() + static_cast<std::ptrdiff_t>(i0));
      std::copy(byy.begin(), byy.end(), yy.begin() + static_cast<std::ptrdiff_t>(i0));
    }
    for (std::size_t i = 0; i < n_scan; ++i) {
      const double xx = (*sum_xx)[i];
      g[i] = xx > 0 ? xy[i] / xx : 0.0;
      chi2[i] = std::max(yy[i] - g[i] * xy[i], 0.0);
    }
  } else {
    std::vector<double> S(nF);
    for (std::size_t i = 0; i < n_scan; ++i) {
      for (std::size_t j = 0; j < nF; ++j) S[j] = T[j * n_scan + i];
      g[i] = closed_form_g(zeta, v, sig, ve, S, &chi2[i]);
    }
  }
  double best_chi2 = kInf;
  for (std::size_t i = 0; i < n_scan; ++i)
    if (chi2[i] < best_chi2) {
      best_chi2 = chi2[i];
      *best_q = q_at(i);
      *best_g = g[i];
    }
}

double detail::sinh_ratio(double a, double c) {
  const double x = std::abs(a);
  const double r = std::exp(x - c) * std::expm1(-2.0 * x) / std::expm1(-2.0 * c);
  return a < 0 ? -r : r;
}

double sinh_profile(double z, double gd, double ell, double u_center, double u_edge, double H) {
  const double h = 0.5 * H;
  return u_center + gd * z + (u_edge - gd * h) * detail::sinh_ratio(z / ell, h / ell);
}

namespace {
// The fixed-edge problem on `shape`'s heights (detail::sinh_problem). Unit sigmas skip the
// division by them (x / 1 == x exactly).
LeastSquaresProblem sinh_problem_on(std::shared_ptr<ShapeCache> shape, std::vector<double> v,
                                    std::vector<double> sigma, double v_edge) {
  struct Data {
    std::shared_ptr<ShapeCache> shape;  // mutable state shared by residual and Jacobian (one thread)
    std::vector<double> v, sigma;
    double ve;
    bool unit;
  };
  const bool unit = std::all_of(sigma.begin(), sigma.end(), [](double x) { return x == 1.0; });
  auto d = std::make_shared<const Data>(Data{std::move(shape), std::move(v), std::move(sigma), v_edge, unit});
  LeastSquaresProblem pr;
  pr.n_params = 2;
  pr.n_residuals = d->shape->zeta().size();
  pr.residual = [d](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
    const double g = p[0], q = p[1];
    const std::vector<double>& S = d->shape->S(q);
    const std::vector<double>& zeta = d->shape->zeta();
    for (std::size_t k = 0; k < zeta.size(); ++k) {
      const double m = g * zeta[k] + (d->ve - g) * S[k];
      r[static_cast<Eigen::Index>(k)] = d->unit ? m - d->v[k] : (m - d->v[k]) / d->sigma[k];
    }
  };
  pr.jacobian = [d](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
    const double g = p[0], q = p[1];
    const std::vector<double>& dS = d->shape->dS_dq(q);
    const std::vector<double>& S = d->shape->S(q);
    const std::vector<double>& zeta = d->shape->zeta();
    for (std::size_t k = 0; k < zeta.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      J(i, 0) = d->unit ? zeta[k] - S[k] : (zeta[k] - S[k]) / d->sigma[k];
      J(i, 1) = d->unit ? (d->ve - g) * dS[k] : (d->ve - g) * dS[k] / d->sigma[k];
    }
  };
  return pr;
}
}  // namespace

LeastSquaresProblem detail::sinh_problem(std::vector<double> zeta, std::vector<double> v,
                                         std::vector<double> sigma, double v_edge) {
  return sinh_problem_on(std::make_shared<ShapeCache>(std::move(zeta)), std::move(v), std::move(sigma),
                         v_edge);
}

SinhFit fit_sinh_profile(std::span<const double> z_in, std::span<const double> u_in,
                         std::span<const double> err_in, double H) {
  return fit_sinh_profile(z_in, u_in, err_in, H, nullptr);
}

SinhFit fit_sinh_profile(std::span<const double> z_in, std::span<const double> u_in,
                         std::span<const double> err_in, double H, SinhFitWorkspace* ws) {
  using internal::fail;
  internal::same_length(kFn, "z", z_in.size(), "u", u_in.size());
  internal::sigmas(kFn, "u_err", err_in, "z", z_in.size());
  internal::all_finite(kFn, "z", z_in);
  internal::all_finite(kFn, "u", u_in);
  if (!(std::isfinite(H) && H > 0)) {
    std::ostringstream os;
    os << "H = " << H << ": must be finite and > 0";
    fail(kFn, os.str());
  }
  const bool weighted = !err_in.empty();
  const std::size_t N = z_in.size();
  const double h = 0.5 * H;

  // Sort by z; z must be distinct.
  std::vector<std::size_t> order(N);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return z_in[a] < z_in[b]; });
  std::vector<double> zs(N), us(N), es(N, 1.0);
  for (std::size_t k = 0; k < N; ++k) {
    zs[k] = z_in[order[k]];
    us[k] = u_in[order[k]];
    if (weighted) es[k] = err_in[order[k]];
  }
  for (std::size_t k = 1; k < N; ++k)
    if (zs[k] == zs[k - 1]) {
      std::ostringstream os;
      os << "z = " << zs[k] << " appears twice: z values must be distinct";
      fail(kFn, os.str());
    }
  const double tol = 1e-12 * h;
  std::vector<std::size_t> fit;  // indices into sorted arrays
  std::size_t interior = 0;
  for (std::size_t k = 0; k < N; ++k) {
    if (std::abs(zs[k]) <= h + tol) fit.push_back(k);
    if (std::abs(zs[k]) < h - tol) ++interior;
  }
  internal::enough_points(kFn, interior, 3, "points with |z| < H/2");

  const Interp ip = interpolation(zs, h, "H/2");
  const Interp im = interpolation(zs, -h, "-H/2");
  const double u_plus = ip.w0 * us[ip.i0] + ip.w1 * us[ip.i1];
  const double u_minus = im.w0 * us[im.i0] + im.w1 * us[im.i1];

  SinhFit out;
  out.u_center = 0.5 * (u_plus + u_minus);
  out.u_edge = 0.5 * (u_plus - u_minus);
  out.points = fit.size();
  out.u_edge_extrapolated = ip.extrapolated || im.extrapolated;

  // Dimensionless data.
  double U = std::abs(out.u_edge);
  for (std::size_t k : fit) U = std::max(U, std::abs(us[k] - out.u_center));
  if (!(U > 0)) U = 1;
  const std::size_t nF = fit.size();
  std::vector<double> zeta(nF), v(nF), sig(nF);
  for (std::size_t j = 0; j < nF; ++j) {
    zeta[j] = std::clamp(zs[fit[j]] / h, -1.0, 1.0);
    v[j] = (us[fit[j]] - out.u_center) / U;
    sig[j] = weighted ? es[fit[j]] / U : 1.0;
  }
  const double ve = out.u_edge / U;

  // Start: scan ln(lambda), gd in closed form at each; or, warm, the previous fit's ln(lambda).
  const double q_lo = std::log(1e-3), q_hi = std::log(1e2);
  double best_q = 0, best_g = 0;
  // One shape cache for every evaluation on these heights: the fit, its final S, the free-edge
  // fit (which starts where the fit ended).
  const auto shape = std::make_shared<ShapeCache>(zeta);
  const bool warm = ws && ws->warm_start && ws->have_start_ && ws->scan_zeta_ == zeta;
  if (warm) {
    best_q = ws->start_q_;
    best_g = closed_form_g(zeta, v, sig, ve, shape->S(best_q));
  } else {
    detail::scan_start(zeta, v, sig, ve, q_lo, q_hi, ws, &best_q, &best_g);
  }

  const LeastSquaresProblem pr = sinh_problem_on(shape, v, sig, ve);
  Eigen::VectorXd p0(2);
  p0 << best_g, best_q;
  const LeastSquaresResult ls = solve_least_squares(pr, p0, {}, /*scale_by_residual=*/false);
  const double g = ls.params[0], q = ls.params[1];
  out.converged = ls.converged;
  out.iterations = ls.iterations;
  out.condition_number = ls.condition_number;
  out.chi2 = weighted ? ls.chi2 : ls.chi2 * U * U;  // unweighted: plain sum of squares, velocity^2
  out.gamma_dot_inf = g * U / h;
  out.ell = h * std::exp(q);

  // Linear propagation of all data noise (including through u(+-H/2)).
  // Normalised noise eps on the sorted data, delta u_i = sigma_i eps_i. The residual response
  // is dr = J dp + M eps with M = -E_F + K W Sigma (E_F: fit-point selection, K = dr/du(+-H/2),
  // W: interpolation weights); each row of M has at most 5 non-zeros, so M is never formed:
  // only J^T M (2 x N) and |M|_F^2 are accumulated (O(N) memory and work).
  //   dp = G eps, G = -(J^T J)^-1 J^T M,  cov = G G^T,
  //   E[chi2] = |(I - J (J^T J)^-1 J^T) M|_F^2 = |M|_F^2 - tr((J^T J)^-1 (J^T M)(J^T M)^T).
  const auto Ni = static_cast<Eigen::Index>(N);
  const std::vector<double> S_final = shape->S(q);
  auto sig_all = [&](std::size_t i) { return weighted ? es[i] / U : 1.0; };
  Eigen::MatrixXd JtM = Eigen::MatrixXd::Zero(2, Ni);
  double M2 = 0;
  for (std::size_t j = 0; j < nF; ++j) {
    const double S = S_final[j];
    const double kp = 0.5 * (1.0 + S) / sig[j], km = 0.5 * (1.0 - S) / sig[j];
    std::array<std::pair<std::size_t, double>, 5> e{{{fit[j], -1.0},
                                                     {ip.i0, kp * ip.w0 * sig_all(ip.i0)},
                                                     {ip.i1, kp * ip.w1 * sig_all(ip.i1)},
                                                     {im.i0, km * im.w0 * sig_all(im.i0)},
                                                     {im.i1, km * im.w1 * sig_all(im.i1)}}};
    for (std::size_t a = 0; a < e.size(); ++a)  // merge repeated columns
      for (std::size_t b = a + 1; b < e.size(); ++b)
        if (e[b].first == e[a].first && e[b].second != 0) {
          e[a].second += e[b].second;
          e[b].second = 0;
        }
    const auto jj = static_cast<Eigen::Index>(j);
    for (const auto& [col, val] : e) {
      if (val == 0) continue;
      M2 += val * val;
      JtM.col(static_cast<Eigen::Index>(col)) += ls.jacobian.row(jj).transpose() * val;
    }
  }
  Eigen::Matrix2d cov = Eigen::Matrix2d::Constant(kInf);
  double dof_eff = kNaN;
  std::string sigma_note;
  if (std::isfinite(ls.condition_number) && ls.covariance.allFinite()) {
    const Eigen::Matrix2d C = ls.covariance;
    const Eigen::Matrix2d A = JtM * JtM.transpose();
    cov = C * A * C;
    dof_eff = M2 - (C * A).trace();
  }
  if (!weighted && cov.allFinite()) {
    // sigma^2 from the scatter. The fixed-edge residuals are not white: the two edge draws move
    // the model coherently over each boundary layer, so chi2 / dof_effective, though unbiased,
    // rests on two random numbers when the points are dense. The residuals of the same model
    // with u(+-H/2) free as well are white: s^2 = chi2_free / (points - 4).
    double s2 = kNaN;
    if (nF >= 5) {
      const auto vv = std::make_shared<const std::vector<double>>(v);
      const std::shared_ptr<ShapeCache>& sh = shape;
      const std::vector<double>* vz = &shape->zeta();
      LeastSquaresProblem fr;
      fr.n_params = 4;
      fr.n_residuals = nF;
      fr.residual = [vz, vv, sh](const Eigen::VectorXd& p, Eigen::VectorXd& r) {
        const double vc = 0.5 * (p[2] + p[3]), vee = 0.5 * (p[2] - p[3]);
        const std::vector<double>& S = sh->S(p[1]);
        for (std::size_t j = 0; j < vz->size(); ++j)
          r[static_cast<Eigen::Index>(j)] = vc + p[0] * (*vz)[j] + (vee - p[0]) * S[j] - (*vv)[j];
      };
      fr.jacobian = [vz, sh](const Eigen::VectorXd& p, Eigen::MatrixXd& J) {
        const std::vector<double>& dS = sh->dS_dq(p[1]);
        const std::vector<double>& S = sh->S(p[1]);
        for (std::size_t j = 0; j < vz->size(); ++j) {
          const auto i = static_cast<Eigen::Index>(j);
          J(i, 0) = (*vz)[j] - S[j];
          J(i, 1) = (0.5 * (p[2] - p[3]) - p[0]) * dS[j];
          J(i, 2) = 0.5 * (1.0 + S[j]);
          J(i, 3) = 0.5 * (1.0 - S[j]);
        }
      };
      Eigen::VectorXd p4(4);
      p4 << g, q, ve, -ve;
      LeastSquaresOptions free_options;
      free_options.covariance = false;  // its chi2 is all that is used
      const LeastSquaresResult lf = solve_least_squares(fr, p4, free_options, false);
      if (lf.converged) s2 = lf.chi2 / static_cast<double>(nF - 4);
    }
    if (!std::isfinite(s2)) {
      s2 = dof_eff > 0 ? ls.chi2 / dof_eff : kNaN;
      sigma_note = "; sigma from chi2 / dof_effective (free-edge fit unavailable)";
    }
    cov *= s2;
    out.sigma_estimate = std::sqrt(s2) * U;
  }
  out.dof_effective = dof_eff;
  const double sg = U / h, sl = out.ell;  // d gd/d g, d ell/d q
  out.gamma_dot_inf_err = std::sqrt(cov(0, 0)) * sg;
  out.ell_err = std::sqrt(cov(1, 1)) * sl;
  out.covariance = cov(0, 1) * sg * sl;
  out.correlation = cov(0, 1) / std::sqrt(cov(0, 0) * cov(1, 1));
  if (std::isfinite(out.correlation))
    out.correlation = std::clamp(out.correlation, -1.0, 1.0);  // rounding when nearly singular
  else out.correlation = kNaN;

  double ss = 0;
  for (std::size_t j = 0; j < nF; ++j) {
    const double rr = ls.residuals[static_cast<Eigen::Index>(j)] * sig[j] * U;
    ss += rr * rr;
  }
  out.rms_residual = std::sqrt(ss / static_cast<double>(nF));

  out.gamma_dot_edge = out.gamma_dot_inf + (out.u_edge - out.gamma_dot_inf * h) * c_coth(h / out.ell) / h;
  out.edge_nonlinearity = out.gamma_dot_inf != 0
                              ? std::abs(out.gamma_dot_edge - out.gamma_dot_inf) / std::abs(out.gamma_dot_inf)
                              : kInf;

  std::ostringstream os;
  os << ls.message;
  std::string why;
  if (!ls.converged) why = "fit failed";
  if (out.ell > h) why += std::string(why.empty() ? "" : ", ") + "ell > H/2 (profile nearly linear)";
  if (!(std::isfinite(out.gamma_dot_inf_err) && std::isfinite(out.ell_err)))
    why += std::string(why.empty() ? "" : ", ") + "errors not finite";
  out.degenerate = !why.empty();
  // Strong correlation is geometry (ell above ~H/6 with the edges held fixed), not failure:
  // reported separately, the errors already carry it.
  out.correlated = !(std::abs(out.correlation) <= 0.99);
  if (out.degenerate) os << "; DEGENERATE: " << why;
  if (out.correlated) os << "; |correlation(gd, ell)| > 0.99: gd and ell strongly correlated";
  if (best_q >= q_hi)
    os << "; the ln(ell) scan preferred its upper bound (50 H): the profile is "
          "indistinguishable from linear";
  if (out.u_edge_extrapolated) os << "; u(+-H/2) extrapolated beyond the data";
  os << sigma_note;
  out.message = os.str();
  if (ws) {
    ws->have_start_ = out.converged && !out.degenerate;
    ws->start_q_ = q;
  }
  return out;
}

double linear_window_measure(const SinhFit& fit, const PowerLaw& law, double Y_b, double P_b) {
  if (!(std::isfinite(Y_b) && Y_b > 0)) throw InputError("linear_window_measure: Y_b must be finite and > 0");
  if (!(std::isfinite(P_b) && P_b > 0)) throw InputError("linear_window_measure: P_b must be finite and > 0");
  const double I_edge = std::abs(fit.gamma_dot_edge) / std::sqrt(P_b);
  if (Y_b == 1) return kInf;
  if (Y_b > 1) {
    const double I_loc = law.I_loc(Y_b * law.mu_c);
    return std::abs(I_edge - I_loc) / I_loc;
  }
  return law.b * std::pow(I_edge, law.alpha) / (law.mu_c * (1.0 - Y_b));
}

}  // namespace nlrheo::calibration
