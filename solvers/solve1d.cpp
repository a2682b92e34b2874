#include "nlrheo/solvers/solve1d.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/ngf1d.hpp"
#include "nlrheo/solvers/threshold.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"

namespace nlrheo {

const char* to_string(FlowStatus s) {
  switch (s) {
    case FlowStatus::Flowing: return "flowing";
    case FlowStatus::Static: return "static";
    case FlowStatus::Failed: return "failed";
  }
  return "?";
}

namespace {
constexpr double kNegInf = -std::numeric_limits<double>::infinity();
// compact6's first solve from a cold start (without the correction) stops after a step of at
// most this size (2-norm) with max|R| <= its square (scaled), where Newton converges
// quadratically; the correction passes, Newton steps themselves, finish it (correct()).
constexpr double kCompact6FirstStop = 0.1;

}  // namespace

Solver1D::Solver1D(Scene scene) : scene_(std::move(scene)), field_(build_stress_field(scene_)) { rebuild(); }
Solver1D::Solver1D(Scene scene, StressField1D field) : scene_(std::move(scene)), field_(std::move(field)) {
  if (field_.mu_a.size() != static_cast<std::size_t>(scene_.n))
    throw InputError("stress field size differs from grid.n");
  rebuild();
}
Solver1D::~Solver1D() = default;
Solver1D::Solver1D(Solver1D&&) noexcept = default;

void Solver1D::set_scene(Scene scene) {
  const bool same_grid = scene.n == scene_.n;
  scene_ = std::move(scene);
  field_ = build_stress_field(scene_);
  if (!same_grid) newton_.reset();
  rebuild();
}

void Solver1D::rebuild() {
  if (scene_.rheology.nu > 0 && !scene_.rheology.is_ngf()) {
    disc_ = make_discretization(scene_.rheology, field_, scene_.solver.scheme,
                                discrete_boundary(scene_.rheology, scene_.bottom, field_.Y.front()),
                                discrete_boundary(scene_.rheology, scene_.top, field_.Y.back()));
    if (newton_) newton_->set_discretization(*disc_);
  }
}

std::vector<double> Solver1D::initial_guess() const {
  const std::size_t n = field_.Y.size();
  const double nu = scene_.rheology.nu, h = field_.h;
  std::vector<double> seed(n, kNegInf), fwd(n), bwd(n), s(n);
  for (std::size_t i = 0; i < n; ++i)
    if (field_.Y[i] > 1) seed[i] = std::log(I_loc_of(scene_.rheology.law, field_.mu_a[i]));
  const DiscreteBoundary lo = discrete_boundary(scene_.rheology, scene_.bottom, field_.Y.front());
  const DiscreteBoundary hi = discrete_boundary(scene_.rheology, scene_.top, field_.Y.back());
  if (!lo.neumann) seed.front() = lo.no_flow ? kNegInf : lo.s_value;
  if (!hi.neumann) seed.back() = hi.no_flow ? kNegInf : hi.s_value;
  auto decay = [&](std::size_t i) { return h * std::sqrt(std::max(1 - field_.Y[i], 0.0) / nu); };
  fwd[0] = seed[0];
  for (std::size_t i = 1; i < n; ++i) fwd[i] = std::max(seed[i], fwd[i - 1] - decay(i));
  bwd[n - 1] = seed[n - 1];
  for (std::size_t i = n - 1; i-- > 0;) bwd[i] = std::max(seed[i], bwd[i + 1] - decay(i));
  for (std::size_t i = 0; i < n; ++i) {
    // ln(e^f + e^b): both walls feed a creeping bulk.
    const double a = std::max(fwd[i], bwd[i]), b = std::min(fwd[i], bwd[i]);
    s[i] = (b == kNegInf) ? a : a + std::log1p(std::exp(b - a));
    if (s[i] == kNegInf) s[i] = std::log(1e-300);
  }
  // Next to a no-flow wall I grows linearly from 0: start from a finite slope.
  if (lo.no_flow) s[0] = 0, s[1] = std::min(s[1], s[2] - std::log(2.0));
  if (hi.no_flow) s[n - 1] = 0, s[n - 2] = std::min(s[n - 2], s[n - 3] - std::log(2.0));
  if (!lo.neumann && !lo.no_flow) s.front() = lo.s_value;
  if (!hi.neumann && !hi.no_flow) s.back() = hi.s_value;
  return s;
}

Solution1D Solver1D::solve() { return solve(std::span<const double>{}); }

Solution1D Solver1D::solve(std::span<const double> s_guess) {
  // NGF is linear in g: a direct solve, with no guess to warm-start from.
  if (scene_.rheology.is_ngf()) return solve_ngf_scene(scene_, field_);
  if (scene_.U_target) return solve_velocity_controlled(s_guess);
  return solve_at_fixed_stress(s_guess);
}

Solution1D Solver1D::solve_at_fixed_stress(std::span<const double> s_guess) {
  Solution1D sol;
  sol.field = field_;
  const std::size_t n = field_.Y.size();
  const auto& opt = scene_.solver;

  if (scene_.rheology.nu == 0) {
    // Local rheology: algebraic, pointwise.
    sol.I.resize(n);
    bool any = false;
    for (std::size_t i = 0; i < n; ++i) {
      sol.I[i] = I_loc_of(scene_.rheology.law, field_.mu_a[i]);
      any = any || sol.I[i] > 0;
    }
    sol.status = any ? FlowStatus::Flowing : FlowStatus::Static;
    sol.method = "local";
    sol.message = any ? "local rheology (nu = 0)" : "local rheology (nu = 0): Y <= 1 everywhere";
    return finish(std::move(sol));
  }

  if (!walls_impose_flow(scene_)) {
    sol.lambda_min = lowest_eigenvalue(threshold_problem(field_, scene_));
    if (sol.lambda_min >= 0) {
      sol.status = FlowStatus::Static;
      sol.method = "eigenvalue";
      sol.I.assign(n, 0.0);
      sol.message = fmt::format("static: lowest eigenvalue of the linearisation about I = 0 is {:.6g} >= 0",
                                sol.lambda_min);
      return finish(std::move(sol));
    }
  }

  std::vector<double> guess =
      s_guess.empty() ? initial_guess() : std::vector<double>(s_guess.begin(), s_guess.end());
  if (guess.size() != n)
    throw InputError(fmt::format("initial guess has {} points, grid has {}", guess.size(), n));
  if (!newton_)
    newton_ =
        std::make_unique<Newton1D>(*disc_, NewtonOptions{opt.tolerance, opt.max_iterations, opt.verbose});

  sol.s = guess;
  bool ok = false;
  // compact6: a warm start takes the correction at its guess; a cold start (and the pseudo-time
  // march below) begins without one, i.e. with compact4.
  if (disc_->sixth_order()) {
    if (s_guess.empty()) {
      disc_->set_correction({});
    } else {
      std::vector<double> tau(n);
      disc_->defect_correction(sol.s.data(), tau.data());
      disc_->set_correction(tau);
    }
  }
  // compact6 from a cold start: the first (compact4) solve only has to bring s close enough for
  // the correction, whose passes then converge to the full tolerance.
  Newton1D::SolveControl first;
  if (disc_->sixth_order() && !disc_->has_correction()) first.early_stop_step = kCompact6FirstStop;
  if (opt.pseudo_time != PseudoTimeMode::Always) {
    sol.newton = newton_->solve(sol.s, first);
    ok = sol.newton.converged;
    sol.method = "newton";
  }
  if (!ok && opt.pseudo_time != PseudoTimeMode::Never) {
    // Start again from the built-in guess (a diverged Newton iterate, or a warm start that
    // failed, is no better), march, and let Newton finish; tighten the switch if Newton fails.
    sol.s = initial_guess();
    disc_->set_correction({});
    PseudoTimeOptions pto;
    pto.verbose = opt.verbose;
    for (int attempt = 0; attempt < 3 && !ok; ++attempt) {
      sol.pseudo_time = pseudo_time_march(*disc_, sol.s, pto);
      sol.used_pseudo_time = true;
      sol.newton = newton_->solve(sol.s, first);
      ok = sol.newton.converged;
      pto.switch_tolerance *= 1e-2;
      if (!sol.pseudo_time.reached && !ok) break;
    }
    sol.method = "pseudo_time+newton";
  }
  if (ok && disc_->sixth_order()) ok = correct(sol);
  bool finite = true;
  for (std::size_t i = 0; i < n; ++i) finite = finite && std::isfinite(sol.s[i]);
  if (!ok || !finite) {
    sol.status = FlowStatus::Failed;
    sol.message =
        fmt::format("Newton did not converge: {} after {} iterations, max|R| = {:.3e}{}", sol.newton.reason,
                    sol.newton.iterations, sol.newton.residual_norm,
                    sol.used_pseudo_time ? "; pseudo-time: " + sol.pseudo_time.message : std::string());
    return sol;
  }
  sol.status = FlowStatus::Flowing;
  sol.message = fmt::format("converged in {} Newton iterations, max|R| = {:.2e}", sol.newton.iterations,
                            sol.newton.residual_norm);
  sol.I.resize(n);
  for (std::size_t i = 0; i < n; ++i) sol.I[i] = std::exp(sol.s[i]);
  if (disc_->no_flow_at_bottom()) sol.I.front() = 0;
  if (disc_->no_flow_at_top()) sol.I.back() = 0;
  return finish(std::move(sol));
}

bool Solver1D::correct(Solution1D& sol) {
  // Each pass is one Newton step on R4(s) + tau(s) = 0 with compact4's Jacobian: tau is
  // recomputed at s and held fixed for the step. The step is taken even when the residual is at
  // its round-off floor: tau often is below it (1e-15 at n = 2817 on the shear cell) while
  // J^-1 tau is not (1e-11 there). tau moves with s only through h^2/240 times a fourth
  // difference, so the passes converge like Newton's steps; they end when a step moves s by
  // <= 1e-10 (2-norm). If they have not within kMaxPasses (the first solve stopped early on an
  // ill-conditioned problem), Newton with its line search solves with the last tau and the
  // passes start again once. A last Newton solve with the final tau then confirms the
  // convergence with the rule of every solve (usually at iteration 0) and gives the reported
  // residual.
  constexpr double kMaxFinalChange = 1e-10;
  constexpr int kMaxPasses = 8;
  const std::size_t n = sol.s.size();
  std::vector<double> tau(n), dx(n);
  Tridiagonal J(n);
  auto absorb = [&](const NewtonResult& r) {
    sol.newton.iterations += r.iterations;
    sol.newton.residual_evaluations += r.residual_evaluations;
    sol.newton.history.insert(sol.newton.history.end(), r.history.begin(), r.history.end());
    sol.newton.residual_norm = r.residual_norm;
    sol.newton.reason = r.reason;
    sol.newton.converged = r.converged;
    return r.converged;
  };
  bool settled = false;
  for (int round = 0; round < 2 && !settled; ++round) {
    if (round > 0 && !absorb(newton_->solve(sol.s))) return false;
    for (int pass = 0; pass < kMaxPasses && !settled; ++pass) {
      // R4 first (it leaves the exponentials that tau reuses), then R = R4 + tau as the residual
      // with tau set computes it.
      disc_->set_correction({});
      disc_->residual(sol.s, dx);
      disc_->defect_correction(sol.s.data(), tau.data());
      disc_->set_correction(tau);
      for (std::size_t i = 0; i < n; ++i) dx[i] += tau[i];
      disc_->jacobian(sol.s, J);
      double r2 = 0;
      for (double v : dx) r2 += v * v;
      // A zero pivot is a failed pass: s stays untouched and Newton takes over from it.
      if (!solve_tridiagonal(J, dx)) break;
      double change = 0;
      for (std::size_t i = 0; i < n; ++i) change += dx[i] * dx[i];
      change = std::sqrt(change);
      if (!std::isfinite(change)) break;  // (s untouched: Newton takes over from it)
      for (std::size_t i = 0; i < n; ++i) sol.s[i] -= dx[i];
      ++sol.corrections;
      ++sol.newton.iterations;
      ++sol.newton.residual_evaluations;
      sol.newton.history.push_back(std::sqrt(r2));
      if (scene_.solver.verbose)
        trace("  compact6 correction {}: |R|_2 = {:.3e}, |ds|_2 = {:.3e}", sol.corrections, std::sqrt(r2),
              change);
      settled = change <= kMaxFinalChange;
    }
  }
  if (!settled) {
    sol.newton.converged = false;
    sol.newton.reason = "compact6 correction did not settle";
    return false;
  }
  return absorb(newton_->solve(sol.s));
}

Solution1D Solver1D::solve_velocity_controlled(std::span<const double> s_guess) {
  // F(x) = ln U(tau) - ln U_target with x = ln(stress parameter): U grows monotonically with
  // the stress, so a bracket, once found, stays valid.
  const double target = std::log(*scene_.U_target);
  const std::size_t n = field_.Y.size();
  const std::vector<double> W = quadrature_weights(n, field_.h, quadrature_order(scene_.solver.scheme));
  std::vector<double> guess(s_guess.begin(), s_guess.end());
  double lo = kNegInf, hi = -kNegInf;  // bracket of the root in x
  double x = std::log(stress_parameter(scene_));
  Solution1D sol;
  constexpr int kMaxOuter = 80;
  // On |ln U - ln U_target|: the inner solve's round-off floor in ln U is ~1e-13 (measured), and
  // dU/dln(tau) = O(1..10), so this fixes tau to ~1e-13 relative.
  constexpr double kTolerance = 1e-12;
  double previous_x = std::numeric_limits<double>::quiet_NaN();
  for (int it = 0; it < kMaxOuter; ++it) {
    stress_parameter(scene_) = std::exp(x);
    field_ = build_stress_field(scene_);
    // A "local" wall needs Y > 1 there: a lower stress is outside the admissible range, which
    // bounds the search from below (the target then needs more stress).
    const bool admissible = (scene_.bottom.type != BoundaryType::Local || field_.Y.front() > 1) &&
                            (scene_.top.type != BoundaryType::Local || field_.Y.back() > 1);
    if (!admissible) {
      lo = std::max(lo, x);
      x = std::isfinite(hi) ? 0.5 * (lo + hi) : x + 0.5;
      continue;
    }
    rebuild();
    sol = solve_at_fixed_stress(guess);
    sol.outer_iterations = it + 1;
    if (sol.status == FlowStatus::Failed) {
      sol.message = fmt::format("velocity control at {} = {:.6g}: {}", stress_parameter_key(scene_.geometry),
                                std::exp(x), sol.message);
      return sol;
    }
    if (sol.status == FlowStatus::Static || sol.wall_velocity <= 0) {
      // No flow at this stress: the target needs more.
      lo = std::max(lo, x);
      x = std::isfinite(hi) ? 0.5 * (lo + hi) : x + 0.5;
      guess.clear();
      continue;
    }
    guess = sol.s;
    const double F = std::log(sol.wall_velocity) - target;
    // Converged; or stalled at the inner solves' attainable accuracy with the stress moving by
    // less than 1e-11 between steps. At n = 1e5 the conditioning of the discrete law (||J^-1|| up
    // to 1e9) leaves ln U noisy at the 1e-8 level (measured: jumps of 1.7e-8 between stresses
    // 3.5e-10 apart), so |F| cannot go lower there; tau is then still fixed to ~1e-9.
    const bool stalled = std::fabs(F) <= 1e-7 && std::fabs(x - previous_x) <= 1e-11 * (1 + std::fabs(x));
    previous_x = x;
    if (std::fabs(F) <= kTolerance || stalled) {
      sol.message += fmt::format("; velocity control: {} = {:.12g} in {} outer steps",
                                 stress_parameter_key(scene_.geometry), std::exp(x), it + 1);
      return sol;
    }
    (F < 0 ? lo : hi) = x;
    // dU/dx = -(dU/ds)^T J^{-1} dR/dx: one tridiagonal solve with the converged Jacobian.
    Tridiagonal J(n);
    disc_->jacobian(sol.s, J);
    std::vector<double> v(n);
    disc_->stress_derivative(sol.s.data(), v.data());
    // A zero pivot leaves no derivative: dU = NaN sends the step below to its fallback.
    const bool solved = solve_tridiagonal(J, v);
    double dU = solved ? 0 : std::numeric_limits<double>::quiet_NaN();
    if (solved) {
      // U is linear in I: U = sum_i q_i I_i, so dU/ds_i = q_i I_i. q from the velocity rule.
      for (std::size_t i = 0; i < n; ++i) {
        double q = W[i] * field_.sign[i] * std::sqrt(field_.P[i]);
        if (field_.origin == VelocityOrigin::OppositeWalls) q *= 0.5;
        if (field_.origin == VelocityOrigin::FixedOuter) q *= field_.r.front() / field_.r[i];
        dU -= q * sol.I[i] * v[i];
      }
    }
    const double dF = dU / sol.wall_velocity;
    if (scene_.solver.verbose)
      trace("  velocity control {:2d}: x = {:.15g}  F = {:.3e}  dF/dx = {:.6g}", it, x, F, dF);
    double step = (dF > 0 && std::isfinite(dF)) ? -F / dF : (F < 0 ? 0.5 : -0.5);
    step = std::clamp(step, -1.0, 1.0);
    double next = x + step;
    if (!(next > lo && next < hi))
      next = (std::isfinite(lo) && std::isfinite(hi)) ? 0.5 * (lo + hi) : x + std::clamp(step, -0.5, 0.5);
    x = next;
  }
  sol.status = FlowStatus::Failed;
  sol.message = fmt::format("velocity control did not converge in {} outer steps (U = {:.6g}, target {:.6g})",
                            kMaxOuter, sol.wall_velocity, *scene_.U_target);
  return sol;
}

Solution1D Solver1D::finish(Solution1D sol) const {
  const std::size_t n = field_.Y.size();
  sol.gamma_dot.resize(n);
  sol.u.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) sol.gamma_dot[i] = field_.sign[i] * sol.I[i] * std::sqrt(field_.P[i]);
  sol.wall_velocity =
      integrate_velocity(field_, sol.gamma_dot, sol.u, field_.r.empty() ? nullptr : &sol.omega,
                         quadrature_order(scene_.solver.scheme));
  sol.tau = field_.tau;
  sol.Y_parameter = stress_parameter(scene_);
  return sol;
}

Solution1D solve_scene(const Scene& scene) { return Solver1D(scene).solve(); }

int quadrature_order(Scheme scheme) { return scheme == Scheme::Compact6 ? 6 : 4; }

namespace {
/// The rule over interval [z_i, z_{i+1}]: the integral of the polynomial through `points` nodes
/// from `first` (four: cubic, weights x h/24; six: quintic, weights x h/1440), centred where the
/// grid allows, shifted at its ends (n < 6: the four-point rule; n < 4: the trapezoid, in the callers).
struct IntervalRule {
  std::size_t first;
  int points;
  double w[6];
  double divisor;
};
IntervalRule interval_rule(std::size_t i, std::size_t n, int order) {
  if (order >= 6 && n >= 6) {
    if (i == 0) return {0, 6, {475, 1427, -798, 482, -173, 27}, 1440};
    if (i == 1) return {0, 6, {-27, 637, 1022, -258, 77, -11}, 1440};
    if (i + 2 == n) return {n - 6, 6, {27, -173, 482, -798, 1427, 475}, 1440};
    if (i + 3 == n) return {n - 6, 6, {-11, 77, -258, 1022, 637, -27}, 1440};
    return {i - 2, 6, {11, -93, 802, 802, -93, 11}, 1440};
  }
  if (i == 0) return {0, 4, {9, 19, -5, 1}, 24};
  if (i + 2 == n) return {n - 4, 4, {1, -5, 19, 9}, 24};
  return {i - 1, 4, {-1, 13, 13, -1}, 24};
}
}  // namespace

// (The fourth-order and trapezoid arithmetic is written exactly as before the sixth-order rule
// was added, so their results are bit-identical.)
void cumulative_integral(std::span<const double> f, double h, std::span<double> C, int order) {
  const std::size_t n = f.size();
  C[0] = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    double step = 0;
    if (n < 4) {
      step = 0.5 * h * (f[i] + f[i + 1]);
    } else {
      const IntervalRule r = interval_rule(i, n, order);
      for (int k = 0; k < r.points; ++k) step += r.w[k] * f[r.first + k];
      step *= h / r.divisor;
    }
    C[i + 1] = C[i] + step;
  }
}

std::vector<double> quadrature_weights(std::size_t n, double h, int order) {
  std::vector<double> W(n, 0.0);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    if (n < 4) {
      W[i] += 0.5 * h, W[i + 1] += 0.5 * h;
      continue;
    }
    const IntervalRule r = interval_rule(i, n, order);
    for (int k = 0; k < r.points; ++k) W[r.first + k] += r.w[k] * h / r.divisor;
  }
  return W;
}

namespace {
/// Cumulative integral of gamma_dot where the shear direction flips (the chute's centre): the
/// velocity has a kink there, and a four-point stencil across it would smear the jump of
/// gamma_dot. Each constant-sign segment gets the fourth-order rule on its own. A flip at a
/// node (tau = 0 there) makes that node the shared end of both segments, each side using its
/// own limit sign * |gamma_dot|; a flip between nodes gets the trapezoid on that one interval.
void integrate_piecewise(const StressField1D& field, std::span<const double> gamma_dot, std::span<double> C,
                         int order) {
  const std::size_t n = gamma_dot.size();
  C[0] = 0;
  std::size_t a = 0;  // first node of the segment
  double sign = field.sign[0];
  while (a + 1 < n) {
    std::size_t b = a;
    while (b + 1 < n && field.sign[b + 1] == sign) ++b;
    std::vector<double> f(b - a + 1), c(b - a + 1);
    for (std::size_t j = a; j <= b; ++j) f[j - a] = sign * std::fabs(gamma_dot[j]);
    cumulative_integral(f, field.h, c, order);
    for (std::size_t j = a + 1; j <= b; ++j) C[j] = C[a] + c[j - a];
    if (b + 1 >= n) break;
    sign = field.sign[b + 1];
    if (field.mu_a[b] == 0) {
      a = b;  // flip at node b
    } else {
      C[b + 1] = C[b] + 0.5 * field.h * (gamma_dot[b] + gamma_dot[b + 1]);
      a = b + 1;
    }
  }
}
}  // namespace

double integrate_velocity(const StressField1D& field, std::span<const double> gamma_dot, std::span<double> u,
                          std::vector<double>* omega, int order) {
  const std::size_t n = gamma_dot.size();
  switch (field.origin) {
    case VelocityOrigin::OppositeWalls: {
      cumulative_integral(gamma_dot, field.h, u, order);
      const double U = 0.5 * u[n - 1];
      for (auto& v : u) v -= U;
      return U;
    }
    case VelocityOrigin::FixedBottom: integrate_piecewise(field, gamma_dot, u, order); return u[n - 1];
    case VelocityOrigin::FixedOuter: {
      // gamma_dot = -r d(omega)/dr: omega(r) = integral from r to R_o of gamma_dot/r'.
      std::vector<double> f(n), C(n);
      for (std::size_t i = 0; i < n; ++i) f[i] = gamma_dot[i] / field.r[i];
      cumulative_integral(f, field.h, C, order);
      omega->resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        (*omega)[i] = C[n - 1] - C[i];
        u[i] = (*omega)[i] * field.r[i];
      }
      return u[0];
    }
  }
  return 0;
}

}  // namespace nlrheo
