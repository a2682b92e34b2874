#include "nlrheo/solvers/solve2d.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/discretization2d.hpp"
#include "nlrheo/solvers/grid_sequence2d.hpp"
#include "nlrheo/solvers/ngf2d.hpp"
#include "petsc_entry.hpp"
#include "petsc_support.hpp"

namespace nlrheo {

// The fine grid's Newton and the discretisation it is bound to (the last solve's, rebound by the
// next; it refers to that solve's scene, so it is used only during a solve). A solve without a
// context has one of its own.
struct Solver2DContext::State {
  std::unique_ptr<Discretization2D> disc;
  std::unique_ptr<Newton2D> newton;  // after disc: destroyed first
};

namespace {

/// Coarse levels are solved to this max|R| (their own scale, h_c^2): the fine grid's Newton
/// corrects the interpolation error, O(h_c^2), which is far larger.
constexpr double kCoarseTolerance = 1e-6;
constexpr double kCoarseFinalStep = 1e-3;  ///< rms of the last step on a coarse level

/// Grid sequencing (docs/numerics.md#grid-sequencing): Newton on each coarse grid of the scene,
/// coarsest first from the built-in guess, each level from the one below, and the last
/// interpolated onto the scene's grid into `s`. False (s untouched) when there is no coarse grid
/// or a level does not converge; the fine solve then starts from the built-in guess.
bool sequence_guess(const Scene2D& scene, bool on_world, std::vector<double>& s,
                    std::vector<Solution2D::Level>& record) {
  if (!scene.solver.grid_sequence) return false;
  const std::vector<StressField2D> fields = coarse_fields(scene.field, 8);
  if (fields.empty()) return false;
  Solver2DOptions coarse = scene.solver;
  coarse.tolerance = std::max(coarse.tolerance, kCoarseTolerance);
  std::vector<double> level_s = initial_guess2d(scene.rheology, fields.front());
  for (std::size_t l = 0; l < fields.size(); ++l) {
    const auto t0 = std::chrono::steady_clock::now();
    // A last step of 1e-6 rms per node leaves an error ~1e-12, far below the interpolation's.
    coarse.max_final_step = kCoarseFinalStep * std::sqrt(static_cast<double>(fields[l].size()));
    if (l > 0) level_s = prolong_log_I(fields[l - 1], level_s, fields[l]);
    const auto disc = make_discretization2d(scene.rheology, fields[l]);
    Newton2D newton(*disc, coarse, on_world);
    const Newton2DResult r = newton.solve(level_s);
    record.push_back({fields[l].n_x, fields[l].n_z, r.iterations, r.linear_iterations, r.converged,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
    if (!r.converged) return false;
  }
  s = prolong_log_I(fields.back(), level_s, scene.field);
  return true;
}

/// The fine grid's Newton on `disc`: the kept one when it fits this scene (rebound to `disc`,
/// this value's stress field), else a new one. The objects of the last solve go before the new
/// ones are made, so two sets never share the memory. `context` (may be null) counts which it was.
Newton2D& fine_newton(Solver2DContext::State& state, std::unique_ptr<Discretization2D> disc,
                      const Solver2DOptions& opt, bool on_world, Solver2DContext* context) {
  if (state.newton && state.newton->fits(disc->field(), opt, on_world)) {
    state.newton->rebind(*disc);
    state.disc = std::move(disc);
    if (context != nullptr) ++context->reused;
    return *state.newton;
  }
  state.newton.reset();
  state.disc = std::move(disc);
  state.newton = std::make_unique<Newton2D>(*state.disc, opt, on_world);
  if (context != nullptr) ++context->built;
  return *state.newton;
}

/// A solve that throws drops the kept objects: a failed PETSc call may leave them half set up.
struct DropOnThrow {
  Solver2DContext::State& state;
  int exceptions = std::uncaught_exceptions();
  ~DropOnThrow() {
    if (std::uncaught_exceptions() > exceptions) state.newton.reset(), state.disc.reset();
  }
};

}  // namespace

void petsc::destroy_solver2d_state(Solver2DContext::State* state) {
  PetscBool finalized = PETSC_FALSE;
  PetscFinalized(&finalized);
  // After PetscFinalize (a context outliving main) its objects are gone with PETSc: destroying
  // them would fault, so the shell is left to the process's exit.
  if (finalized == PETSC_FALSE) delete state;
}

Solution2D petsc::solve_scene2d(const Scene2D& scene, bool on_world, const std::vector<double>* start,
                                Solver2DContext* context) {
  if (scene.rheology.is_ngf()) return solve_ngf_scene2d(scene, on_world);  // linear in g: one sparse solve
  const auto t0 = std::chrono::steady_clock::now();
  const StressField2D& f = scene.field;
  const std::size_t N = f.size();
  Solution2D sol;
  sol.field = &f;
  const auto& opt = scene.solver;
  auto finish = [&](Solution2D& r) {
    r.gamma_dot.resize(N);
    // gamma_dot = I sqrt(P/rho)/d; tau is the magnitude of the shear stress (>= 0).
    for (std::size_t k = 0; k < N; ++k) r.gamma_dot[k] = r.I[k] * std::sqrt(f.P[k]);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };

  bool any_fixed = false, any_yield = false;
  for (std::size_t k = 0; k < N; ++k)
    any_fixed = any_fixed || !std::isnan(f.s_fixed[k]), any_yield = any_yield || f.Y[k] > 1;

  if (scene.rheology.nu == 0) {
    sol.I.resize(N);
    for (std::size_t k = 0; k < N; ++k) sol.I[k] = I_loc_of(scene.rheology.law, f.mu_a[k]);
    sol.status = any_yield ? Status2D::Flowing : Status2D::Static;
    sol.method = "local";
    sol.message = any_yield ? "local rheology (nu = 0)" : "local rheology (nu = 0): Y <= 1 everywhere";
    finish(sol);
    return sol;
  }
  if (!any_fixed && !any_yield) {
    sol.I.assign(N, 0.0);
    sol.status = Status2D::Static;
    sol.method = "static";
    sol.message =
        "static: no side fixes I and Y <= 1 everywhere, so -nu Laplacian + (1 - Y) has no negative "
        "eigenvalue and I = 0 is the only solution";
    finish(sol);
    return sol;
  }

  Solver2DContext::State own;
  if (context != nullptr && context->state() == nullptr) context->state() = new Solver2DContext::State;
  Solver2DContext::State& state = context != nullptr ? *context->state() : own;
  const DropOnThrow drop{state};
  Newton2D& newton = fine_newton(state, make_discretization2d(scene.rheology, f), opt, on_world, context);
  sol.ranks = newton.ranks();
  // The built-in guess only when a path needs it: a warm start that converges does not (its
  // computation was ~4 % of a warm solve at 512^2).
  std::vector<double> guess_kept;
  auto guess = [&]() -> const std::vector<double>& {
    if (guess_kept.empty()) guess_kept = initial_guess2d(scene);
    return guess_kept;
  };
  bool ok = false;
  using PT = Solver2DOptions::PseudoTime;
  // A warm start (a sweep's previous value, docs/sweeps.md#field2d): Newton from it alone; its
  // fixed sides take this scene's values. On failure the cold path below runs as if unstarted.
  if (start != nullptr && start->size() == N && opt.pseudo_time != PT::Always) {
    sol.s = *start;
    for (std::size_t k = 0; k < N; ++k)
      if (!std::isnan(f.s_fixed[k])) sol.s[k] = f.s_fixed[k];
    sol.newton = newton.solve(sol.s);
    ok = sol.newton.converged;
    sol.method = "warm+newton";
  }
  if (!ok) sol.s = guess();
  if (!ok && opt.pseudo_time != PT::Always) {
    const bool sequenced = sequence_guess(scene, on_world, sol.s, sol.levels);
    sol.newton = newton.solve(sol.s);
    ok = sol.newton.converged;
    sol.method = sequenced ? "grid_sequence+newton" : "newton";
    if (!ok && sequenced) {  // the coarse grids' answer was no basin: start again from the guess
      sol.s = guess();
      sol.newton = newton.solve(sol.s);
      ok = sol.newton.converged;
      sol.method = "newton";
    }
  }
  if (!ok && opt.pseudo_time != PT::Never) {
    sol.s = guess();  // a diverged Newton iterate is no better than the guess
    double switch_tolerance = 1e-5;
    for (int attempt = 0; attempt < 3 && !ok; ++attempt) {
      sol.pseudo_time = newton.march(sol.s, switch_tolerance);
      sol.used_pseudo_time = true;
      sol.newton = newton.solve(sol.s);
      ok = sol.newton.converged;
      switch_tolerance *= 1e-2;
      if (!sol.pseudo_time.reached && !ok) break;
    }
    sol.method = "pseudo_time+newton";
  }
  bool finite = true;
  for (double v : sol.s) finite = finite && std::isfinite(v);
  if (!ok || !finite) {
    sol.status = Status2D::Failed;
    sol.message =
        fmt::format("Newton did not converge: {} after {} iterations, max|R| = {:.3e}{}", sol.newton.reason,
                    sol.newton.iterations, sol.newton.residual_norm,
                    sol.used_pseudo_time ? "; pseudo-time: " + sol.pseudo_time.message : std::string());
    if (!any_fixed)
      sol.message +=
          " (no side fixes I: below the flow threshold the answer is I = 0, which ln I cannot reach)";
    sol.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return sol;
  }
  sol.status = Status2D::Flowing;
  sol.message = fmt::format("converged in {} Newton iterations ({} Krylov), max|R| = {:.2e}",
                            sol.newton.iterations, sol.newton.linear_iterations, sol.newton.residual_norm);
  sol.I.resize(N);
  for (std::size_t k = 0; k < N; ++k) sol.I[k] = std::exp(sol.s[k]);
  finish(sol);
  if (scene.antiplane) {
    std::vector<double> gx(N), gz(N);
    for (std::size_t k = 0; k < N; ++k) {
      gx[k] = sol.gamma_dot[k] * std::cos(f.direction[k]);
      gz[k] = sol.gamma_dot[k] * std::sin(f.direction[k]);
    }
    sol.velocity_mismatch = newton.integrate_gradient(gx, gz, sol.u);
    sol.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return sol;
}

}  // namespace nlrheo
