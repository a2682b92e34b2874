#include "nlrheo/solvers/solve1d.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/solvers/threshold.hpp"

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

bool both_neumann(const Scene& s) {
  return s.bottom.type == BoundaryType::Neumann && s.top.type == BoundaryType::Neumann;
}
}  // namespace

Solver1D::Solver1D(Scene scene) : scene_(std::move(scene)), field_(build_stress_field(scene_)) {
  if (scene_.rheology.nu > 0) {
    disc_ = make_discretization(scene_.rheology, field_, scene_.solver.scheme,
                                discrete_boundary(scene_.rheology, scene_.bottom, field_.Y.front()),
                                discrete_boundary(scene_.rheology, scene_.top, field_.Y.back()));
  }
}
Solver1D::~Solver1D() = default;
Solver1D::Solver1D(Solver1D&&) noexcept = default;

std::vector<double> Solver1D::initial_guess() const {
  const std::size_t n = field_.Y.size();
  const double nu = scene_.rheology.nu, h = field_.h;
  std::vector<double> seed(n, kNegInf), fwd(n), bwd(n), s(n);
  for (std::size_t i = 0; i < n; ++i)
    if (field_.Y[i] > 1) seed[i] = std::log(I_loc_of(scene_.rheology.law, field_.mu_a[i]));
  const DiscreteBoundary lo = discrete_boundary(scene_.rheology, scene_.bottom, field_.Y.front());
  const DiscreteBoundary hi = discrete_boundary(scene_.rheology, scene_.top, field_.Y.back());
  if (!lo.neumann) seed.front() = lo.s_value;
  if (!hi.neumann) seed.back() = hi.s_value;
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
  if (!lo.neumann) s.front() = lo.s_value;
  if (!hi.neumann) s.back() = hi.s_value;
  return s;
}

Solution1D Solver1D::solve() {
  if (scene_.rheology.nu == 0 || both_neumann(scene_)) return solve(std::span<const double>{});
  const auto guess = initial_guess();
  return solve(guess);
}

Solution1D Solver1D::solve(std::span<const double> s_guess) {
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

  if (both_neumann(scene_)) {
    sol.lambda_min = lowest_eigenvalue_neumann(field_.Y, scene_.rheology.nu, field_.h);
    if (sol.lambda_min >= 0) {
      sol.status = FlowStatus::Static;
      sol.method = "eigenvalue";
      sol.I.assign(n, 0.0);
      sol.message = fmt::format("static: lowest eigenvalue of the linearisation about I = 0 is {:.6g} >= 0",
                                sol.lambda_min);
      return finish(std::move(sol));
    }
  }

  std::vector<double> guess = s_guess.empty() ? initial_guess() : std::vector<double>(s_guess.begin(), s_guess.end());
  if (guess.size() != n) throw InputError(fmt::format("initial guess has {} points, grid has {}", guess.size(), n));
  if (!newton_) newton_ = std::make_unique<Newton1D>(*disc_, NewtonOptions{opt.tolerance, opt.max_iterations, opt.verbose});

  sol.s = guess;
  bool ok = false;
  if (opt.pseudo_time != PseudoTimeMode::Always) {
    sol.newton = newton_->solve(sol.s);
    ok = sol.newton.converged;
    sol.method = "newton";
  }
  if (!ok && opt.pseudo_time != PseudoTimeMode::Never) {
    // Start again from the guess (a diverged Newton iterate is no better), march, and let
    // Newton finish; tighten the switch if Newton still fails.
    sol.s = guess;
    PseudoTimeOptions pto;
    pto.verbose = opt.verbose;
    for (int attempt = 0; attempt < 3 && !ok; ++attempt) {
      sol.pseudo_time = pseudo_time_march(*disc_, sol.s, pto);
      sol.used_pseudo_time = true;
      sol.newton = newton_->solve(sol.s);
      ok = sol.newton.converged;
      pto.switch_tolerance *= 1e-2;
      if (!sol.pseudo_time.reached && !ok) break;
    }
    sol.method = "pseudo_time+newton";
  }
  bool finite = true;
  for (double v : sol.s) finite = finite && std::isfinite(v);
  if (!ok || !finite) {
    sol.status = FlowStatus::Failed;
    sol.message = fmt::format("Newton did not converge: {} after {} iterations, max|R| = {:.3e}{}",
                              sol.newton.reason, sol.newton.iterations, sol.newton.residual_norm,
                              sol.used_pseudo_time ? "; pseudo-time: " + sol.pseudo_time.message : std::string());
    return sol;
  }
  sol.status = FlowStatus::Flowing;
  sol.message = fmt::format("converged in {} Newton iterations, max|R| = {:.2e}", sol.newton.iterations,
                            sol.newton.residual_norm);
  sol.I.resize(n);
  for (std::size_t i = 0; i < n; ++i) sol.I[i] = std::exp(sol.s[i]);
  return finish(std::move(sol));
}

Solution1D Solver1D::finish(Solution1D sol) const {
  const std::size_t n = field_.Y.size();
  sol.gamma_dot.resize(n);
  sol.u.assign(n, 0.0);
  // gamma_dot = sign(tau) I sqrt(P/rho)/d; tau > 0 in every scene.
  for (std::size_t i = 0; i < n; ++i) sol.gamma_dot[i] = sol.I[i] * std::sqrt(field_.P[i]);
  sol.wall_velocity = integrate_velocity(sol.gamma_dot, field_.h, sol.u);
  return sol;
}

Solution1D solve_scene(const Scene& scene) { return Solver1D(scene).solve(); }

double integrate_velocity(std::span<const double> f, double h, std::span<double> u) {
  const std::size_t n = f.size();
  u[0] = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    double step;
    if (n < 4) {
      step = 0.5 * h * (f[i] + f[i + 1]);
    } else if (i == 0) {
      // Cubic through the first four points, integrated over [z_0, z_1].
      step = h / 24 * (9 * f[0] + 19 * f[1] - 5 * f[2] + f[3]);
    } else if (i + 2 == n) {
      step = h / 24 * (9 * f[n - 1] + 19 * f[n - 2] - 5 * f[n - 3] + f[n - 4]);
    } else {
      step = h / 24 * (-f[i - 1] + 13 * f[i] + 13 * f[i + 1] - f[i + 2]);
    }
    u[i + 1] = u[i] + step;
  }
  const double U = 0.5 * u[n - 1];
  for (auto& v : u) v -= U;
  return U;
}

}  // namespace nlrheo
