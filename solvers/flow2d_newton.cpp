// The coupled anti-plane solve on PETSc: the grid sequence over the levels of flow2d_level.cpp,
// the gradient law's fallback to NGF's field, and the outputs' fields from the unknowns
// (docs/numerics.md#coupled-flows).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>

#include <fmt/format.h>

#include "flow2d_level.hpp"
#include "flow2d_residual.hpp"
#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "petsc_entry.hpp"
#include "petsc_handles.hpp"
#include "petsc_support.hpp"

namespace nlrheo {

namespace {

// NGF's parameters that match the gradient law near yield (docs/physics.md#ngf): mu_s = mu_c,
// A = sqrt(nu mu_c), b the slope of mu(I) between 0 and I = 0.01.
NgfParams ngf_analogue(const FlowScene& s) {
  const double mu_c = critical_friction(s.rheology.law), I_ref = 1e-2;
  return {std::sqrt(s.rheology.nu * mu_c), mu_c, (mu_of(s.rheology.law, I_ref) - mu_c) / I_ref};
}

constexpr double kCoarseTolerance = 1e-2;  ///< max |R| at which a coarse level stops

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The fallbacks below (NGF's field, the slope continuation) run whole solves of other scenes,
// which do not take the slope continuation themselves: a steeper channel that failed would start
// one of its own, and so on without end (a first version did; benchmarks/RESULTS.md
// #coupled-flows).
thread_local bool t_inner_solve = false;

struct InnerSolve {  // restores the flag as it was (inner solves nest), also when a solve throws
  bool was = t_inner_solve;
  InnerSolve() { t_inner_solve = true; }
  ~InnerSolve() { t_inner_solve = was; }
  InnerSolve(const InnerSolve&) = delete;
  InnerSolve& operator=(const InnerSolve&) = delete;
};

/// Degrees: the slope continuation gives up below (measured on the shipped channel: 1e-3 solved
/// no slope of 15.5-16 degrees that 0.01 missed, reaching 15.65 instead of 15.72, and its failure
/// at 15.5 took 52 s instead of 19).
constexpr double kSmallestSlopeStep = 0.01;

struct SlopeMarch {
  bool converged = false;
  double theta_start = 0;
  int slopes = 0, newton = 0, residual_evaluations = 0;  ///< newton, evaluations: over all its solves
  double reached = 0;         ///< the gentlest slope solved (0: not even the steepest start)
  std::vector<double> x;      ///< the unknowns at the scene's slope (when converged)
  flow2d::LevelOutcome last;  ///< the last slope's Newton solve
};

// From the first of theta + 2, 4, 8, 16 degrees (below the law's largest friction) that solves
// cold, down to theta in steps of a quarter of the way, growing 1.5x after a converged slope and
// halving after a failed one (down to kSmallestSlopeStep).
SlopeMarch march_down_slope(const FlowScene& scene, bool on_world, MPI_Comm comm) {
  SlopeMarch m;
  const double mu_max = scene.rheology.is_ngf() ? 1e300 : max_friction(scene.rheology.law);
  const double theta_max = std::min(60.0, std::atan(0.99 * mu_max) * 180 / M_PI);
  for (double extra : {2.0, 4.0, 8.0, 16.0}) {
    m.theta_start = std::min(scene.theta + extra, theta_max);
    if (m.theta_start <= scene.theta) return m;
    const FlowScene steeper = with_slope(scene, m.theta_start);
    const FlowSolution start = petsc::solve_flow2d(steeper, on_world, nullptr);
    m.newton += start.newton_iterations, m.residual_evaluations += start.residual_evaluations;
    if (start.converged) {
      m.x = start.unknowns;
      m.reached = m.theta_start;
      break;
    }
    if (m.theta_start >= theta_max) return m;
  }
  if (m.x.empty()) return m;
  double step = (m.theta_start - scene.theta) / 4;
  while (m.reached > scene.theta && step >= kSmallestSlopeStep) {
    const double next = std::max(scene.theta, m.reached - step);
    const FlowScene s = next == scene.theta ? scene : with_slope(scene, next);
    m.last = flow2d::solve_flow_level(s, m.x, comm, 0);
    m.newton += m.last.newton, m.residual_evaluations += m.last.residual_evaluations;
    if (m.last.converged) m.x = m.last.x, m.reached = next, step *= 1.5, ++m.slopes;
    else step /= 2;
  }
  m.converged = m.reached == scene.theta;  // reached moves only on a converged slope
  return m;
}

}  // namespace

FlowSolution petsc::solve_flow2d(const FlowScene& scene, bool on_world, const std::vector<double>* warm) {
  const auto start = std::chrono::steady_clock::now();
  petsc::ensure_initialized();
  const MPI_Comm comm = on_world ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
  // Grid sequencing (coarsening rule below); the coarsest level
  // starts from the built-in guess, each finer one from the interpolated solution below it
  // (measured: docs/numerics.md#coupled-flows; the gradient law's Newton has no basin from the
  // built-in guess on fine grids). A coarse level that fails still hands its last iterate on
  // (below); only the finest level's failure is the solve's.
  std::vector<std::pair<int, int>> sizes = {{scene.n_x, scene.n_z}};
  // Both directions halve while both have >= 8 cells; then only a direction whose cells are
  // still much finer than the other's (a thin layer, n_z = 4, keeps coarsening in r). Measured:
  // levels coarser than that (cells 4 d wide in the shipped split bottom) only fail.
  const double L_x = scene.x1 - scene.x0, L_z = scene.z1;
  for (;;) {
    auto [n_x, n_z] = sizes.back();
    const bool x_finer = L_x / n_x < 0.75 * L_z / n_z, z_finer = L_z / n_z < 0.75 * L_x / n_x;
    const bool both = n_x >= 8 && n_z >= 8;
    const bool cx = both || (n_x >= 8 && x_finer), cz = both || (n_z >= 8 && z_finer);
    if (!cx && !cz) break;
    sizes.push_back({cx ? (n_x + 1) / 2 : n_x, cz ? (n_z + 1) / 2 : n_z});
  }
  FlowSolution sol;
  sol.scene = &scene;
  sol.method = "newton";
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  auto show = [&](const char* what) {  // the progress line of the level just pushed
    const auto& l = sol.levels.back();
    if (scene.solver.progress && rank == 0)
      trace("  {} {} x {} cells: {} after {} Newton and {} pseudo-time steps, {:.2f} s", what, l.n_x, l.n_z,
            l.converged ? "converged" : "not converged", l.newton_iterations, l.pseudo_time_steps, l.seconds);
  };
  auto push_level = [&](const FlowScene& grid, const flow2d::LevelOutcome& out,
                        std::chrono::steady_clock::time_point level_start) {
    sol.levels.push_back(
        {grid.n_x, grid.n_z, out.newton, out.pseudo_time_steps, out.converged, seconds_since(level_start)});
    sol.levels.back().linear = out.linear;
    sol.levels.back().preconditioner_builds = out.preconditioner_builds;
  };
  FlowScene previous;
  std::vector<double> guess;
  if (warm != nullptr && warm->size() == scene.cells() * static_cast<std::size_t>(scene.dof())) {
    // Continuation: the fine grid from the neighbouring solution (each cell's unknowns at the same
    // index, on the new scene's grid), no sequencing; measured in docs/sweeps.md#coupled-flows.
    const auto level_start = std::chrono::steady_clock::now();
    flow2d::LevelOutcome out = flow2d::solve_flow_level(scene, *warm, comm, 0);
    sol.newton_iterations += out.newton;
    sol.residual_evaluations += out.residual_evaluations;
    sol.residual_norm = out.residual;
    push_level(scene, out, level_start);
    show("continuation,");
    if (out.converged) {
      sol.method = "continuation";
      sol.converged = true;
      sol.worst = out.worst;
      guess = std::move(out.x);
      sizes.clear();  // done: no sequencing
    }
  }
  for (std::size_t level = sizes.size(); level-- > 0;) {
    FlowScene grid = level == 0 ? scene : with_grid(scene, sizes[level].first, sizes[level].second);
    // A coarse level's answer is only the next one's guess, whose interpolation error is far
    // above 1e-2 (the prolonged guess starts at max|R| ~ 3): it stops there. Measured 1e-4 ->
    // 1e-2 with the kept preconditioner: the finest level's Newton steps unchanged, -10..-30 % CPU
    // (docs/numerics.md#coupled-flows).
    if (level > 0) grid.solver.tolerance = std::max(grid.solver.tolerance, kCoarseTolerance);
    guess = previous.cells() == 0 ? flow2d_initial_guess(grid) : flow2d_prolong(previous, guess, grid);
    // A coarse level only helps: it gets a short pseudo-time budget before it is passed over.
    const auto level_start = std::chrono::steady_clock::now();
    flow2d::LevelOutcome out = flow2d::solve_flow_level(grid, std::move(guess), comm, level == 0 ? 300 : 100);
    sol.newton_iterations += out.newton;
    sol.pseudo_time_steps += out.pseudo_time_steps;
    sol.residual_evaluations += out.residual_evaluations;
    if (out.pseudo_time) sol.method = "pseudo_time+newton";
    sol.residual_norm = out.residual;
    push_level(grid, out, level_start);
    show("level");
    sol.worst = out.worst;
    guess = std::move(out.x);
    sol.converged = out.converged;
    // A failed level's last (finite) iterate still starts the next one: measured, it is closer
    // than the built-in guess (NGF, R_s = 80 d: converges instead of failing; the shipped scenes
    // take 10-25 % fewer Newton steps).
    const bool finite = std::all_of(guess.begin(), guess.end(), [](double v) { return std::isfinite(v); });
    previous = finite ? grid : FlowScene{};
    // The gradient law goes to NGF's field (below) at its first failed level: measured, a finer
    // level from the built-in guess does not converge either when a coarser one did not.
    if (!out.converged && !scene.rheology.is_ngf()) break;
  }
  if (!sol.converged && !scene.rheology.is_ngf()) {
    // The gradient law from NGF's velocity field: near yield the two models coincide (mu_s = mu_c,
    // A^2 = nu mu_c, b the law's slope at I = 0.01), and NGF's Newton has the wider basin.
    FlowScene ngf = scene;
    ngf.rheology = ngf_rheology(ngf_analogue(scene));
    if (scene.solver.progress && rank == 0) trace("  the gradient law failed: NGF's analogue for a start");
    const FlowSolution start = [&] {
      const InnerSolve inner;
      return solve_flow2d(ngf, on_world);
    }();
    if (start.converged) {
      // NGF's whole state: its velocity, and ln I and ln mu of its stresses (not mu from the
      // gradient law's non-local row, which the second differences of NGF's I would upset).
      std::vector<double> x0(scene.cells() * 3);
      for (std::size_t c = 0; c < scene.cells(); ++c)
        x0[c * 3] = start.unknowns[c * 2], x0[c * 3 + 1] = std::log(start.I[c]),
               x0[c * 3 + 2] = std::log(start.mu[c]);
      const auto level_start = std::chrono::steady_clock::now();
      flow2d::LevelOutcome out = flow2d::solve_flow_level(scene, std::move(x0), comm, 300);
      sol.newton_iterations += start.newton_iterations + out.newton;
      sol.pseudo_time_steps += out.pseudo_time_steps;
      sol.residual_norm = out.residual;
      push_level(scene, out, level_start);
      show("from NGF's field,");
      sol.method = "ngf+" + std::string(out.pseudo_time ? "pseudo_time+newton" : "newton");
      sol.converged = out.converged;
      sol.worst = out.worst;
      guess = std::move(out.x);
    } else {
      sol.method = "ngf+newton (NGF's own solve failed: " + start.message + ")";
    }
  }
  std::string march_note;  // what the slope continuation found, for a failure's message
  // A channel near its threshold: the sequence (and NGF's start) can fail where the flow exists,
  // the finest level's Newton without a basin from the prolonged guess (measured on the shipped
  // channel's 80 x 40 cells: cold solves fail at 17-18.5 degrees, continuation down from 20 finds
  // every flow to 16.25; docs/numerics.md#coupled-flows). Continuation in the slope: a steeper
  // channel solved cold, then walked down to the scene's slope, each slope from the last.
  // (At tan(theta) <= mu_c rest is the answer: below.)
  const double tan_theta = std::tan(scene.theta * M_PI / 180), mu_c = critical_friction(scene.rheology.law);
  if (!sol.converged && scene.geometry == FlowGeometry::Channel && warm == nullptr && !t_inner_solve &&
      tan_theta > mu_c) {
    const auto level_start = std::chrono::steady_clock::now();
    const SlopeMarch m = [&] {
      const InnerSolve inner;
      return march_down_slope(scene, on_world, comm);
    }();
    sol.newton_iterations += m.newton;
    sol.residual_evaluations += m.residual_evaluations;
    if (scene.solver.progress && rank == 0)
      trace("  slope continuation from theta = {:.4g}: {}", m.theta_start,
            m.converged ? fmt::format("{} slopes", m.slopes) : std::string("failed"));
    if (m.converged) {
      push_level(scene, m.last, level_start);
      sol.method = fmt::format("slope_continuation from theta = {:.4g}", m.theta_start);
      sol.converged = true;
      sol.residual_norm = m.last.residual;
      sol.worst = m.last.worst;
      guess = m.x;
    } else if (m.reached > 0) {
      march_note = fmt::format(
          "; continued in the slope from theta = {:.4g}, the channel flows down to theta = {:.4g} but no "
          "further",
          m.theta_start, m.reached);
    } else {
      march_note =
          fmt::format("; a steeper channel (theta up to {:.4g}) did not solve either", m.theta_start);
    }
  }
  // A failure on a coarse level leaves that level's unknowns: the outputs show them on the
  // scene's grid.
  const auto& last = sol.levels.back();
  if (guess.size() != scene.cells() * scene.dof())
    guess = flow2d_prolong(with_grid(scene, last.n_x, last.n_z), guess, scene);
  sol.unknowns = std::move(guess);
  PetscMPIInt size = 1;
  MPI_Comm_size(comm, &size);
  sol.ranks = size;

  // The fields of the outputs, from the unknowns (the same evaluation as the residual's).
  const std::size_t n = scene.cells();
  const int dof = scene.dof();
  sol.v.resize(n), sol.I.resize(n), sol.mu.resize(n), sol.gamma_dot.resize(n);
  if (scene.rheology.is_ngf()) sol.g.resize(n);
  auto get = [&](int ii, int jj, int k) { return sol.unknowns[scene.index(ii, jj) * dof + k]; };
  for (int j = 0; j < scene.n_z; ++j)
    for (int i = 0; i < scene.n_x; ++i) {
      const std::size_t c = scene.index(i, j);
      const flow2d::Stencil<double> u = flow2d::load_stencil<double>(scene, get, i, j);
      double R[3];
      flow2d::CellState<double> st;
      flow2d::cell_residual(scene, i, j, u, R, &st);
      sol.v[c] = flow2d::velocity_of(scene, u.a0[0]);
      sol.gamma_dot[c] = std::sqrt(st.gamma_dot2);
      sol.mu[c] = st.mu;
      sol.I[c] = scene.rheology.is_ngf() ? sol.gamma_dot[c] / std::sqrt(scene.P[c]) : std::exp(u.a1[0]);
      if (scene.rheology.is_ngf()) sol.g[c] = std::exp(u.a1[0]);
    }
  sol.message =
      sol.converged
          ? fmt::format("converged: max |R| = {:.2e}, {} Newton steps on {} grid levels", sol.residual_norm,
                        sol.newton_iterations, sol.levels.size())
          : fmt::format(
                "not converged on the {} x {} grid: max |R| = {:.2e} after {} Newton steps ({} "
                "pseudo-time steps), largest in the {} row at {} = {:.3g}, z = {:.3g}",
                last.n_x, last.n_z, sol.residual_norm, last.newton_iterations, last.pseudo_time_steps,
                sol.worst.row, scene.polar ? "r" : "y", sol.worst.x, sol.worst.z);
  sol.message += march_note;
  if (!sol.converged && sol.worst.negative_law_cells > 0)
    sol.message += fmt::format(
        "; the gradient law asks for mu < 0 (nu Laplacian(I)/I > 1) in {} cells, most at {} = {:.3g}, z = "
        "{:.3g}; where the shear rate vanishes at a point (an axis, a corner of two walls at one speed) "
        "the law has no regular solution (docs/physics.md#coupled-flows)",
        sol.worst.negative_law_cells, scene.polar ? "r" : "y", sol.worst.negative_x, sol.worst.negative_z);
  // A channel no steeper than the friction threshold has rest as an exact answer (the wide
  // incline's stress, |tau|/P = tan(theta) <= mu_c in every cell and no wall shear), which the
  // unknowns ln I or ln g cannot reach: the failure says so.
  if (!sol.converged && scene.geometry == FlowGeometry::Channel && tan_theta <= mu_c)
    sol.message += fmt::format(
        "; tan(theta) = {:.4g} <= {} = {:.4g}: the layer can rest (v = 0 with the incline's stress), "
        "a state the solver's unknowns (ln I, ln g) cannot reach; steepen the channel above the "
        "threshold (docs/physics.md#coupled-flows)",
        tan_theta, scene.rheology.is_ngf() ? "mu_s" : "mu_c", mu_c);
  sol.seconds = seconds_since(start);
  return sol;
}

}  // namespace nlrheo
