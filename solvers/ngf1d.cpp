// The 1D NGF solve (include/nlrheo/solvers/ngf1d.hpp; docs/physics.md#ngf).
#include "nlrheo/solvers/ngf1d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/solvers/threshold.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"

namespace nlrheo {

namespace {

constexpr int kMaxCorrectionPasses = 60;
// compact6's passes stop when a pass moves g by at most this, relative to max|g|: the
// correction is then at the round-off of the tridiagonal solve.
constexpr double kCorrectionSettled = 1e-14;

// The wall value of g (Dirichlet rows) or NaN for a Neumann wall.
double wall_value(const NgfParams& ngf, const BoundaryCondition& bc, double mu, double P) {
  switch (bc.type) {
    case BoundaryType::Dirichlet: return bc.g;
    case BoundaryType::Local: return bc.factor * ngf.g_loc(mu, P);
    case BoundaryType::Neumann: return std::numeric_limits<double>::quiet_NaN();
  }
  return 0;
}

/// The linear system T g = rhs of one scheme, and what compact6's correction needs.
struct FluiditySystem {
  Tridiagonal T;
  std::vector<double> rhs, k, q;  // k = |mu - mu_s|/A^2, q = k g_loc: F = k g - q
  bool neumann_lo = false, neumann_hi = false;
};

FluiditySystem assemble(const NgfParams& ngf, const StressField1D& f, Scheme scheme,
                        const BoundaryCondition& lo, const BoundaryCondition& hi) {
  const std::size_t n = f.z.size();
  const double h2 = f.h * f.h;
  FluiditySystem S{Tridiagonal(n), std::vector<double>(n), std::vector<double>(n), std::vector<double>(n)};
  for (std::size_t i = 0; i < n; ++i) {
    S.k[i] = ngf.inverse_xi2(f.mu_a[i]);
    S.q[i] = S.k[i] * ngf.g_loc(f.mu_a[i], f.P[i]);
  }
  const bool polar = !f.r.empty();
  const bool numerov = scheme != Scheme::SecondOrder && !polar;
  // Mirror index for a Neumann wall: node -1 is node 1, node n is node n-2.
  auto at = [&](const std::vector<double>& v, long j) {
    if (j < 0) j = -j;
    if (j >= static_cast<long>(n)) j = 2 * static_cast<long>(n) - 2 - j;
    return v[static_cast<std::size_t>(j)];
  };
  for (std::size_t i = 0; i < n; ++i) {
    const long m = static_cast<long>(i) - 1, p = static_cast<long>(i) + 1;
    double lower = 0, diag = 0, upper = 0, rhs = 0;
    if (polar) {
      // (1/r)(r g')' conservatively: w+ (g_{i+1} - g_i) + w- (g_{i-1} - g_i) = h^2 F_i.
      const double wp = (f.r[i] + 0.5 * f.h) / f.r[i], wm = (f.r[i] - 0.5 * f.h) / f.r[i];
      lower = wm, upper = wp, diag = -(wp + wm) - h2 * S.k[i], rhs = -h2 * S.q[i];
    } else if (numerov) {
      const double c = h2 / 12;
      lower = 1 - c * at(S.k, m), upper = 1 - c * at(S.k, p), diag = -2 - 10 * c * S.k[i];
      rhs = -c * (at(S.q, m) + 10 * S.q[i] + at(S.q, p));
    } else {
      lower = 1, upper = 1, diag = -2 - h2 * S.k[i], rhs = -h2 * S.q[i];
    }
    // A Neumann end's ghost is the mirror node: its coupling folds onto the inner neighbour.
    if (i == 0) upper += lower, lower = 0;
    if (i + 1 == n) lower += upper, upper = 0;
    S.T.lower[i] = lower, S.T.diag[i] = diag, S.T.upper[i] = upper, S.rhs[i] = rhs;
  }
  auto dirichlet = [&](std::size_t i, double value) {
    S.T.lower[i] = 0, S.T.upper[i] = 0, S.T.diag[i] = 1, S.rhs[i] = value;
  };
  const double g_lo = wall_value(ngf, lo, f.mu_a.front(), f.P.front());
  const double g_hi = wall_value(ngf, hi, f.mu_a.back(), f.P.back());
  S.neumann_lo = std::isnan(g_lo), S.neumann_hi = std::isnan(g_hi);
  if (!S.neumann_lo) dirichlet(0, g_lo);
  if (!S.neumann_hi) dirichlet(n - 1, g_hi);
  return S;
}

// compact6's correction (h^2/240) delta^4 F of every non-Dirichlet row (discretization1d.hpp):
// the centred fourth difference, the mirror at a Neumann wall, the six-point one-sided one
// next to a Dirichlet wall.
void correction(const FluiditySystem& S, const std::vector<double>& g, double h, std::vector<double>& tau) {
  const long n = static_cast<long>(g.size());
  std::vector<double> F(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) F[i] = S.k[i] * g[i] - S.q[i];
  auto at = [&](long j) {
    if (j < 0) j = -j;
    if (j >= n) j = 2 * n - 2 - j;
    return F[static_cast<std::size_t>(j)];
  };
  const double c = h * h / 240;
  for (long i = 0; i < n; ++i) {
    double d4 = 0;
    const bool fixed_lo = !S.neumann_lo, fixed_hi = !S.neumann_hi;
    if ((i == 0 && fixed_lo) || (i == n - 1 && fixed_hi)) {
      d4 = 0;  // Dirichlet row
    } else if (i == 1 && fixed_lo) {
      d4 = 2 * F[0] - 9 * F[1] + 16 * F[2] - 14 * F[3] + 6 * F[4] - F[5];
    } else if (i == n - 2 && fixed_hi) {
      const auto e = static_cast<std::size_t>(n - 1);
      d4 = 2 * F[e] - 9 * F[e - 1] + 16 * F[e - 2] - 14 * F[e - 3] + 6 * F[e - 4] - F[e - 5];
    } else {
      d4 = at(i - 2) - 4 * at(i - 1) + 6 * at(i) - 4 * at(i + 1) + at(i + 2);
    }
    tau[static_cast<std::size_t>(i)] = c * d4;
  }
}

double row_residual(const FluiditySystem& S, const std::vector<double>& g, const std::vector<double>& tau,
                    double h) {
  const std::size_t n = g.size();
  double r = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double v = S.T.diag[i] * g[i] - S.rhs[i] + (tau.empty() ? 0.0 : tau[i]);
    if (i > 0) v += S.T.lower[i] * g[i - 1];
    if (i + 1 < n) v += S.T.upper[i] * g[i + 1];
    const bool dirichlet_row = S.T.diag[i] == 1 && S.T.lower[i] == 0 && S.T.upper[i] == 0;
    r = std::max(r, std::fabs(v) / (dirichlet_row ? 1.0 : h * h));
  }
  return r;
}

}  // namespace

NgfFluidity solve_ngf_fluidity(const NgfParams& ngf, const StressField1D& field, Scheme scheme,
                               const BoundaryCondition& bottom, const BoundaryCondition& top) {
  NgfFluidity out;
  const FluiditySystem S = assemble(ngf, field, scheme, bottom, top);
  out.g = S.rhs;
  std::vector<double> scratch(out.g.size()), tau;
  if (!solve_tridiagonal(S.T, out.g.data(), out.g.data(), scratch.data())) {
    out.message = "NGF: zero pivot in the tridiagonal solve of the fluidity equation";
    return out;
  }
  if (scheme == Scheme::Compact6 && field.r.empty()) {
    tau.assign(out.g.size(), 0.0);
    std::vector<double> next(out.g.size());
    bool settled = false;
    while (!settled && out.correction_passes < kMaxCorrectionPasses) {
      correction(S, out.g, field.h, tau);
      for (std::size_t i = 0; i < next.size(); ++i) next[i] = S.rhs[i] - tau[i];
      if (!solve_tridiagonal(S.T, next.data(), next.data(), scratch.data())) {
        out.message = "NGF: zero pivot in a compact6 correction pass";
        return out;
      }
      double change = 0, scale = 0;
      for (std::size_t i = 0; i < next.size(); ++i)
        change = std::max(change, std::fabs(next[i] - out.g[i])), scale = std::max(scale, std::fabs(next[i]));
      out.g.swap(next);
      ++out.correction_passes;
      settled = change <= kCorrectionSettled * scale;
    }
    if (!settled) {
      out.message = fmt::format("NGF: compact6 correction did not settle in {} passes", kMaxCorrectionPasses);
      return out;
    }
    correction(S, out.g, field.h, tau);
  }
  for (double v : out.g)
    if (!std::isfinite(v)) {
      out.message = "NGF: non-finite fluidity";
      return out;
    }
  out.residual = row_residual(S, out.g, tau, field.h);
  out.ok = true;
  return out;
}

namespace {

// One solve at the scene's stress: threshold, fluidity, I, gamma_dot, u.
Solution1D solve_at_stress(const Scene& scene, const StressField1D& field) {
  Solution1D sol;
  sol.field = field;
  const std::size_t n = field.z.size();
  const NgfParams& ngf = scene.rheology.ngf;
  sol.newton.converged = true;
  sol.newton.reason = "direct solve (NGF is linear in g)";
  auto finish = [&](Solution1D s) {
    s.gamma_dot.resize(n);
    s.u.assign(n, 0.0);
    // gamma_dot = g mu exactly (also at P = 0, where I = g mu/sqrt(P) is unbounded).
    for (std::size_t i = 0; i < n; ++i) s.gamma_dot[i] = field.sign[i] * s.g[i] * field.mu_a[i];
    s.wall_velocity = integrate_velocity(field, s.gamma_dot, s.u, field.r.empty() ? nullptr : &s.omega,
                                         quadrature_order(scene.solver.scheme));
    s.tau = field.tau;
    s.Y_parameter = stress_parameter(scene);
    return s;
  };
  if (!walls_impose_flow(scene)) {
    // The threshold operator -A^2 psi'' + (mu_s - mu) psi is mu_s (-nu psi'' + (1 - Y) psi)
    // with the mapped nu = A^2/mu_s and Y = mu/mu_s: the gradient model's Sturm count applies.
    sol.lambda_min = lowest_eigenvalue(threshold_problem(field, scene));
    if (sol.lambda_min >= 0) {
      sol.status = FlowStatus::Static;
      sol.method = "eigenvalue";
      sol.I.assign(n, 0.0);
      sol.g.assign(n, 0.0);
      sol.message = fmt::format(
          "static: lowest eigenvalue of the NGF linearisation about g = 0 is {:.6g} >= 0 (divided by mu_s)",
          sol.lambda_min);
      return finish(std::move(sol));
    }
  }
  NgfFluidity fl = solve_ngf_fluidity(ngf, field, scene.solver.scheme, scene.bottom, scene.top);
  sol.method = "ngf_direct";
  sol.corrections = fl.correction_passes;
  sol.newton.residual_norm = fl.residual;
  if (!fl.ok) {
    sol.status = FlowStatus::Failed;
    sol.newton.converged = false;
    sol.newton.reason = fl.message;
    sol.message = fl.message;
    return sol;
  }
  sol.g = std::move(fl.g);
  sol.I.resize(n);
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    // I = gamma_dot / sqrt(P) = g mu / sqrt(P). At P = 0 (an incline's free surface) I is
    // unbounded while gamma_dot = g mu stays finite: profile.csv reports the neighbour's I there.
    sol.I[i] = field.P[i] > 0 ? sol.g[i] * field.mu_a[i] / std::sqrt(field.P[i]) : 0.0;
    any = any || sol.g[i] > 0;
  }
  if (n >= 2) {
    if (!(field.P.back() > 0)) sol.I.back() = sol.I[n - 2];
    if (!(field.P.front() > 0)) sol.I.front() = sol.I[1];
  }
  sol.status = any ? FlowStatus::Flowing : FlowStatus::Static;
  sol.message = fmt::format("NGF: one direct solve{}, max|R| = {:.2e}",
                            fl.correction_passes > 0
                                ? fmt::format(" and {} compact6 correction passes", fl.correction_passes)
                                : std::string(),
                            fl.residual);
  return finish(std::move(sol));
}

// ln U(x) - ln U_target as a bracketed secant in x = ln(stress parameter): U grows with the
// stress, so a bracket, once found, stays valid.
Solution1D solve_velocity_controlled(Scene scene) {
  const double target = std::log(*scene.U_target);
  constexpr int kMaxOuter = 200;
  constexpr double kTolerance = 1e-12;  // on |ln U - ln U_target|
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  double F_lo = 0, F_hi = 0;
  int last_side = 0;
  double x = std::log(stress_parameter(scene));
  Solution1D sol;
  for (int it = 0; it < kMaxOuter; ++it) {
    stress_parameter(scene) = std::exp(x);
    const StressField1D field = build_stress_field(scene);
    const bool admissible = (scene.bottom.type != BoundaryType::Local || field.Y.front() > 1) &&
                            (scene.top.type != BoundaryType::Local || field.Y.back() > 1);
    double F = -std::numeric_limits<double>::infinity();
    if (admissible) {
      sol = solve_at_stress(scene, field);
      sol.outer_iterations = it + 1;
      if (sol.status == FlowStatus::Failed) {
        sol.message = fmt::format("velocity control at {} = {:.6g}: {}", stress_parameter_key(scene.geometry),
                                  std::exp(x), sol.message);
        return sol;
      }
      if (sol.status == FlowStatus::Flowing && sol.wall_velocity > 0)
        F = std::log(sol.wall_velocity) - target;
    }
    if (std::fabs(F) <= kTolerance) {
      sol.message += fmt::format("; velocity control: {} = {:.12g} in {} outer steps",
                                 stress_parameter_key(scene.geometry), std::exp(x), it + 1);
      return sol;
    }
    // Illinois: when the same end moves twice running, halve the other end's F, so the
    // secant does not stall against a fixed end (superlinear convergence).
    const int side = F < 0 ? -1 : 1;
    if (side == last_side && std::isfinite(F_lo) && std::isfinite(F_hi)) (side < 0 ? F_hi : F_lo) *= 0.5;
    last_side = side;
    if (F < 0) lo = x, F_lo = F;
    else hi = x, F_hi = F;
    if (!std::isfinite(lo)) x -= 0.5;
    else if (!std::isfinite(hi)) x += 0.5;
    else if (std::isfinite(F_lo) && hi - lo > 1e-15 * (1 + std::fabs(x))) {
      // Secant on the bracket (regula falsi), bisection when it would land at an end.
      const double s = lo - F_lo * (hi - lo) / (F_hi - F_lo);
      x = (s > lo + 0.01 * (hi - lo) && s < hi - 0.01 * (hi - lo)) ? s : 0.5 * (lo + hi);
    } else if (std::isfinite(F_lo)) {
      break;  // the bracket has closed to round-off without |F| <= tolerance
    } else {
      x = 0.5 * (lo + hi);
    }
  }
  sol.status = FlowStatus::Failed;
  sol.message =
      fmt::format("NGF velocity control did not converge in {} outer steps (U = {:.6g}, target {:.6g})",
                  kMaxOuter, sol.wall_velocity, *scene.U_target);
  return sol;
}

}  // namespace

Solution1D solve_ngf_scene(const Scene& scene, const StressField1D& field) {
  if (scene.U_target) return solve_velocity_controlled(scene);
  return solve_at_stress(scene, field);
}

}  // namespace nlrheo
