// The stopping-angle estimator: the threshold law fitted to flowing/stopped brackets by the
// likelihood of interval-censored data (nlrheo/calibration/threshold_fit.hpp;
// docs/nu_estimators.md#stopping-angle).
#include "nlrheo/calibration/threshold_fit.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using P2 = std::array<double, 2>;

double x_of(double h) { return kPi * kPi / (4 * h * h); }  // (pi/(2h))^2: the lowest mode's

// ln(Phi(b) - Phi(a)), a < b, accurate in both tails (erfc of the side away from the mass).
double log_phi_interval(double a, double b) {
  const double s = std::sqrt(2.0);
  double p;
  if (a > 0) p = 0.5 * (std::erfc(a / s) - std::erfc(b / s));
  else if (b < 0) p = 0.5 * (std::erfc(-b / s) - std::erfc(-a / s));
  else p = 1 - 0.5 * (std::erfc(-a / s) + std::erfc(b / s));
  if (p > 1e-300) return std::log(p);
  // Both ends far in one tail: the tail beyond the nearer end (Mills' ratio), so the optimiser
  // still sees a slope towards the bracket.
  const double t = a > 0 ? a : -b;
  return -0.5 * t * t - std::log(t * std::sqrt(2 * kPi));
}

struct Data {
  std::vector<StoppingBracket> b;
  ThresholdModel model;
  double sigma;
};

double nll(const Data& d, const P2& p) {
  double s = 0;
  for (const auto& k : d.b) {
    const double f = threshold_theta_stop(d.model, p, k.h);
    if (!std::isfinite(f)) return std::numeric_limits<double>::infinity();
    const double lo = std::isnan(k.theta_stopped) ? -std::numeric_limits<double>::infinity()
                                                  : (k.theta_stopped - f) / d.sigma;
    const double hi = std::isnan(k.theta_flowing) ? std::numeric_limits<double>::infinity()
                                                  : (k.theta_flowing - f) / d.sigma;
    s -= log_phi_interval(lo, hi);
  }
  return s;
}

// Nelder-Mead: -ln L is smooth but the model is nonlinear in (mu_c, nu); a derivative-free
// simplex is robust for two parameters, and the Hessian is taken separately at its end.
P2 nelder_mead(const std::function<double(const P2&)>& f, P2 x0, P2 step, int* iterations) {
  std::array<P2, 3> s{x0, x0, x0};
  s[1][0] += step[0], s[2][1] += step[1];
  std::array<double, 3> v{f(s[0]), f(s[1]), f(s[2])};
  int it = 0;
  for (; it < 4000; ++it) {
    std::array<int, 3> o{0, 1, 2};
    std::sort(o.begin(), o.end(), [&](int a, int b) { return v[a] < v[b]; });
    const P2 best = s[o[0]], mid = s[o[1]], worst = s[o[2]];
    const double fb = v[o[0]], fm = v[o[1]], fw = v[o[2]];
    if (std::fabs(fw - fb) <= 1e-14 * (1 + std::fabs(fb)) &&
        std::fabs(worst[0] - best[0]) + std::fabs(mid[0] - best[0]) <= 1e-12 * (1 + std::fabs(best[0])))
      break;
    const P2 c{0.5 * (best[0] + mid[0]), 0.5 * (best[1] + mid[1])};
    auto along = [&](double t) { return P2{c[0] + t * (worst[0] - c[0]), c[1] + t * (worst[1] - c[1])}; };
    const P2 r = along(-1);
    const double fr = f(r);
    auto put = [&](const P2& x, double fx) { s[o[2]] = x, v[o[2]] = fx; };
    if (fr < fb) {
      const P2 e = along(-2);
      const double fe = f(e);
      fe < fr ? put(e, fe) : put(r, fr);
    } else if (fr < fm) {
      put(r, fr);
    } else {
      const P2 k = fr < fw ? along(-0.5) : along(0.5);
      const double fk = f(k);
      if (fk < std::min(fr, fw)) put(k, fk);
      else
        for (int j : {o[1], o[2]}) {  // shrink towards the best
          s[j] = P2{0.5 * (s[j][0] + best[0]), 0.5 * (s[j][1] + best[1])};
          v[j] = f(s[j]);
        }
    }
  }
  *iterations = it;
  return s[std::min_element(v.begin(), v.end()) - v.begin()];
}

// The minimum of -ln L over parameter j with parameter i held at t: the minimum is bracketed
// by walking downhill from the estimate in growing steps, then narrowed by golden sections.
double profile_at(const Data& d, int i, double t, P2 p, double scale) {
  const int j = 1 - i;
  p[i] = t;
  auto g = [&](double y) {
    P2 q = p;
    q[j] = y;
    return nll(d, q);
  };
  double a = p[j] - scale, m = p[j], b = p[j] + scale;
  double fa = g(a), fm = g(m), fb = g(b);
  for (int k = 0; k < 60 && !(fm <= fa && fm <= fb); ++k) {
    if (fa < fm) b = m, fb = fm, m = a, fm = fa, a = m - 2 * (b - m), fa = g(a);
    else a = m, fa = fm, m = b, fm = fb, b = m + 2 * (m - a), fb = g(b);
  }
  const double r = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = b - r * (b - a), x2 = a + r * (b - a), f1 = g(x1), f2 = g(x2);
  for (int k = 0; k < 100 && b - a > 1e-12 * (1 + std::fabs(m)); ++k) {
    if (f1 < f2) b = x2, x2 = x1, f2 = f1, x1 = b - r * (b - a), f1 = g(x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + r * (b - a), f2 = g(x2);
  }
  return std::min({f1, f2, fm});
}
}  // namespace

double bracket_log_likelihood(const StoppingBracket& k, double f, double sigma) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!std::isfinite(f)) return -inf;
  const double lo = std::isnan(k.theta_stopped) ? -inf : (k.theta_stopped - f) / sigma;
  const double hi = std::isnan(k.theta_flowing) ? inf : (k.theta_flowing - f) / sigma;
  return log_phi_interval(lo, hi);
}

double bracket_saturated_log_likelihood(const StoppingBracket& k, double sigma) {
  if (std::isnan(k.theta_stopped) || std::isnan(k.theta_flowing)) return 0.0;
  const double half = 0.5 * (k.theta_flowing - k.theta_stopped) / sigma;
  return log_phi_interval(-half, half);
}

double threshold_theta_stop(ThresholdModel m, const P2& p, double h) {
  const double t = m == ThresholdModel::Gradient ? p[0] * (1 + p[1] * x_of(h)) : p[0] + p[1] * p[1] * x_of(h);
  return t > 0 ? std::atan(t) / kDeg : kNaN;
}

ThresholdFit fit_threshold(const std::vector<StoppingBracket>& brackets, ThresholdModel model,
                           const ThresholdFitOptions& options) {
  if (!(options.sigma_deg > 0) || !std::isfinite(options.sigma_deg))
    throw InputError(
        fmt::format("threshold fit: sigma = {} deg: must be a finite number > 0", options.sigma_deg));
  int two_sided = 0;
  for (const auto& k : brackets) {
    const std::string who = fmt::format("threshold fit: bracket {} (h = {})", k.label, k.h);
    if (!(k.h > 0) || !std::isfinite(k.h))
      throw InputError(fmt::format("{}: h must be a finite number > 0", who));
    if (std::isnan(k.theta_stopped) && std::isnan(k.theta_flowing))
      throw InputError(fmt::format("{}: neither a stopped nor a flowing angle", who));
    for (double t : {k.theta_stopped, k.theta_flowing})
      if (!std::isnan(t) && !(t > 0 && t < 90))
        throw InputError(fmt::format("{}: angle {} deg: must lie in (0, 90)", who, t));
    if (!std::isnan(k.theta_stopped) && !std::isnan(k.theta_flowing)) {
      if (!(k.theta_stopped < k.theta_flowing))
        throw InputError(
            fmt::format("{}: stopped at {} deg but flowed at {}: the stopped angle must be "
                        "below the flowing one",
                        who, k.theta_stopped, k.theta_flowing));
      ++two_sided;
    }
  }
  if (two_sided < 2)
    throw InputError(
        fmt::format("threshold fit: {} brackets with a stopped and a flowing angle: two "
                    "parameters need at least 2 (at distinct h)",
                    two_sided));
  const Data d{brackets, model, options.sigma_deg};

  // Start: tan(bracket middle) = a + c x by least squares over the two-sided brackets.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& k : brackets)
    if (!std::isnan(k.theta_stopped) && !std::isnan(k.theta_flowing)) {
      const double x = x_of(k.h), y = std::tan(0.5 * (k.theta_stopped + k.theta_flowing) * kDeg);
      sx += x, sy += y, sxx += x * x, sxy += x * y;
    }
  const double n = two_sided, det = n * sxx - sx * sx;
  double c = det > 0 ? (n * sxy - sx * sy) / det : 0.0;
  double a = (sy - c * sx) / n;
  if (!(a > 0)) a = sy / n, c = 0;
  c = std::max(c, 1e-6 * a);
  P2 x0 = model == ThresholdModel::Gradient ? P2{a, c / a} : P2{a, std::sqrt(c)};
  P2 step{0.05 * x0[0], 0.2 * x0[1] + 1e-3};
  ThresholdFit fit;
  fit.model = model;
  auto f = [&](const P2& p) { return nll(d, p); };
  int its = 0, total = 0;
  P2 p = x0;
  for (int restart = 0; restart < 3; ++restart) {  // restarts shake off a collapsed simplex
    p = nelder_mead(f, p, step, &its);
    total += its;
    step = {0.01 * std::fabs(p[0]) + 1e-6, 0.05 * std::fabs(p[1]) + 1e-4};
  }
  const double f0 = f(p);
  if (!std::isfinite(f0))
    throw NumericalError(
        fmt::format("threshold fit: no finite likelihood found (last point {}, {})", p[0], p[1]));
  fit.value = p;
  fit.log_likelihood = -f0;

  // Hessian of -ln L by central differences; covariance = its inverse.
  const P2 hstep{1e-4 * std::max(std::fabs(p[0]), 1e-3), 1e-4 * std::max(std::fabs(p[1]), 1e-2)};
  auto at = [&](double di, double dj) { return f(P2{p[0] + di * hstep[0], p[1] + dj * hstep[1]}); };
  const double h00 = (at(1, 0) - 2 * f0 + at(-1, 0)) / (hstep[0] * hstep[0]);
  const double h11 = (at(0, 1) - 2 * f0 + at(0, -1)) / (hstep[1] * hstep[1]);
  const double h01 = (at(1, 1) - at(1, -1) - at(-1, 1) + at(-1, -1)) / (4 * hstep[0] * hstep[1]);
  const double hdet = h00 * h11 - h01 * h01;
  fit.converged = h00 > 0 && h11 > 0 && hdet > 0;
  if (fit.converged) {
    fit.error = {std::sqrt(h11 / hdet), std::sqrt(h00 / hdet)};
    fit.correlation = -h01 / std::sqrt(h00 * h11);
    fit.message = fmt::format("maximum of ln L found ({} simplex steps); errors from the Hessian", total);
  } else {
    fit.error = {kNaN, kNaN};
    fit.correlation = kNaN;
    fit.message = fmt::format(
        "the likelihood has no curved maximum here (Hessian not positive definite: {:.3g}, {:.3g}, {:.3g}); "
        "the brackets do not determine both parameters",
        h00, h01, h11);
  }
  // Profile likelihood: where -ln L, re-minimised over the other parameter, rises by 1/2.
  for (int i = 0; i < 2; ++i)
    for (int side = 0; side < 2; ++side) {
      const double dir = side == 0 ? -1 : 1;
      double inside = p[i],
             step_i = std::isfinite(fit.error[i]) ? fit.error[i] : 0.1 * std::fabs(p[i]) + 1e-3;
      double outside = kNaN;
      for (int k = 0; k < 40; ++k) {
        const double t = p[i] + dir * step_i;
        if (profile_at(d, i, t, p, hstep[1 - i] * 100) - f0 >= 0.5) {
          outside = t;
          break;
        }
        inside = t, step_i *= 2;
      }
      double bound = kNaN;
      if (std::isfinite(outside)) {
        for (int k = 0; k < 50; ++k) {
          const double m = 0.5 * (inside + outside);
          (profile_at(d, i, m, p, hstep[1 - i] * 100) - f0 >= 0.5 ? outside : inside) = m;
        }
        bound = 0.5 * (inside + outside);
      }
      fit.profile[i][side] = bound;
    }
  // The saturated model puts every f_k at its bracket's middle (a one-sided bracket: L = 1).
  double sat = 0;
  for (const auto& k : brackets)
    if (!std::isnan(k.theta_stopped) && !std::isnan(k.theta_flowing))
      sat += log_phi_interval(-0.5 * (k.theta_flowing - k.theta_stopped) / d.sigma,
                              0.5 * (k.theta_flowing - k.theta_stopped) / d.sigma);
  fit.deviance = 2 * (f0 + sat);
  fit.dof = static_cast<int>(brackets.size()) - 2;
  for (const auto& k : brackets) {
    const double th = threshold_theta_stop(model, p, k.h);
    fit.theta_model.push_back(th);
    const bool above = std::isnan(k.theta_stopped) || th >= k.theta_stopped;
    const bool below = std::isnan(k.theta_flowing) || th <= k.theta_flowing;
    fit.inside += above && below;
  }
  return fit;
}

std::vector<StoppingBracket> brackets_from_stopping(const nlohmann::json& stopping_brackets) {
  std::vector<StoppingBracket> out;
  auto number = [](const nlohmann::json& j, const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : kNaN;
  };
  for (const auto& b : stopping_brackets) {
    StoppingBracket k;
    k.h = std::isfinite(number(b, "h_deposit")) ? number(b, "h_deposit") : number(b, "h_nominal");
    k.theta_stopped = number(b, "theta_stopped");
    k.theta_flowing = number(b, "theta_flowing");
    k.label = fmt::format("h_nominal = {:g}", number(b, "h_nominal"));
    if (std::isnan(k.theta_stopped) && std::isnan(k.theta_flowing)) continue;
    out.push_back(k);
  }
  return out;
}

nlohmann::json threshold_fit_json(const std::vector<StoppingBracket>& brackets,
                                  const ThresholdFitOptions& options) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json bj = nlohmann::json::array();
  for (const auto& k : brackets)
    bj.push_back({{"label", k.label},
                  {"h", k.h},
                  {"theta_stopped", number(k.theta_stopped)},
                  {"theta_flowing", number(k.theta_flowing)}});
  nlohmann::json out = {
      {"brackets", bj},
      {"sigma_deg", options.sigma_deg},
      {"method",
       "maximum likelihood of interval-censored stopping angles: each bracket's Phi((theta_flowing - "
       "f)/sigma) "
       "- Phi((theta_stopped - f)/sigma), f = the model's theta_stop(h); errors from the Hessian of -ln L, "
       "profile-likelihood intervals beside them (docs/nu_estimators.md#stopping-angle)"}};
  const struct {
    ThresholdModel m;
    const char *key, *p0, *p1, *law;
  } models[] = {
      {ThresholdModel::Gradient, "gradient", "mu_c", "nu", "theta_stop = atan(mu_c (1 + nu pi^2/(4 h^2)))"},
      {ThresholdModel::Ngf, "ngf", "mu_s", "A", "theta_stop = atan(mu_s + A^2 pi^2/(4 h^2))"}};
  for (const auto& m : models) {
    const ThresholdFit f = fit_threshold(brackets, m.m, options);
    nlohmann::json j;
    const char* names[] = {m.p0, m.p1};
    for (int i = 0; i < 2; ++i)
      j[names[i]] = {{"value", f.value[i]},
                     {"error", number(f.error[i])},
                     {"profile_interval", {number(f.profile[i][0]), number(f.profile[i][1])}}};
    j["correlation"] = number(f.correlation);
    j["law"] = m.law;
    j["log_likelihood"] = f.log_likelihood;
    j["deviance"] = f.deviance;
    j["dof"] = f.dof;
    j["inside_brackets"] = f.inside;
    j["theta_stop_model"] = f.theta_model;
    j["converged"] = f.converged;
    j["message"] = f.message;
    out[m.key] = j;
  }
  return out;
}

}  // namespace nlrheo::calibration
