// The coupled anti-plane solve on PETSc: the DMDA (dof unknowns per cell, star stencil of width
// 1), the residual and exact Jacobian callbacks over each rank's cells (flow2d_residual.hpp), Newton
// with a line search and a direct solve per step, and pseudo-transient continuation when Newton
// needs a basin (docs/numerics.md#coupled-flows).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>

#include <fmt/format.h>

#include "flow2d_residual.hpp"
#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/flow2d.hpp"
#include "petsc_entry.hpp"
#include "petsc_handles.hpp"
#include "petsc_support.hpp"

namespace nlrheo {

namespace {

using flow2d::Stencil;

struct FlowNewton {
  const FlowScene& s;
  MPI_Comm comm;
  petsc::Handle<DM> da;
  petsc::Handle<SNES> snes;
  petsc::Handle<Mat> J;
  petsc::Handle<Vec> old;  ///< the pseudo-time step's start (global vector)
  double shift = 0;        ///< 1/dt of pseudo-time; 0 for the steady equations
  double tolerance = 0;    ///< on max |R| for the current stage
  int max_iterations = 0;
  std::exception_ptr error;
  int residual_evaluations = 0;
  double last_inf = 0;

  FlowNewton(const FlowScene& scene, MPI_Comm c) : s(scene), comm(c) {}

  // The pseudo-time rows: the velocity relaxes in the momentum row (in units of the velocity
  // scale unless it is the dimensionless logistic variable).
  double velocity_row_scale() const { return s.logistic_velocity ? 1.0 : s.velocity_scale; }
  // NGF's fluidity has dynamics of its own (the fluidity equation relaxes in time); the gradient
  // law's I and mu are instantaneous functions of the velocity field (ln I by the kinematic row,
  // mu by the non-local row), so only the momentum rows relax: implicit Euler on the transient
  // flow, a stable fourth-order diffusion of v (docs/numerics.md#coupled-flows). A pseudo-time
  // term on ln I there would act through the kinematic row as a shift of order one, not 1/dt.
  bool relax_field() const { return s.rheology.is_ngf(); }

  static PetscErrorCode residual(DMDALocalInfo* info, void* x_, void* f_, void* ctx) {
    auto* self = static_cast<FlowNewton*>(ctx);
    try {
      self->eval_residual(info, static_cast<PetscScalar**>(x_), static_cast<PetscScalar**>(f_));
    } catch (...) {
      self->error = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  void eval_residual(DMDALocalInfo* info, PetscScalar** x, PetscScalar** f) {
    const int dof = s.dof();
    PetscScalar** x0 = nullptr;
    if (shift > 0) NLRHEO_PETSC(DMDAVecGetArrayRead(da, old, &x0));
    bool finite = true;
    for (PetscInt j = info->ys; j < info->ys + info->ym; ++j)
      for (PetscInt i = info->xs; i < info->xs + info->xm; ++i) {
        auto get = [&](int ii, int jj, int k) { return static_cast<double>(x[jj][ii * dof + k]); };
        const Stencil<double> u = flow2d::load_stencil<double>(s, get, i, j);
        double R[3] = {0, 0, 0};
        flow2d::cell_residual(s, i, j, u, R);
        if (shift > 0) {
          R[0] -= shift * (x[j][i * dof] - x0[j][i * dof]) / velocity_row_scale();
          if (relax_field()) R[dof - 1] -= shift * (x[j][i * dof + 1] - x0[j][i * dof + 1]);
        }
        for (int k = 0; k < dof; ++k) {
          f[j][i * dof + k] = R[k];
          finite = finite && std::isfinite(R[k]);
        }
      }
    if (x0) NLRHEO_PETSC(DMDAVecRestoreArrayRead(da, old, &x0));
    ++residual_evaluations;
    // A trial step overflowed (or a shear rate vanished): the line search backs off.
    if (!finite) SNESSetFunctionDomainError(snes);
  }

  static PetscErrorCode jacobian(DMDALocalInfo* info, void* x_, Mat, Mat P, void* ctx) {
    auto* self = static_cast<FlowNewton*>(ctx);
    try {
      if (self->s.dof() == 3) self->assemble<15>(info, static_cast<PetscScalar**>(x_), P);
      else self->assemble<10>(info, static_cast<PetscScalar**>(x_), P);
      NLRHEO_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
      NLRHEO_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
    } catch (...) {
      self->error = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  template <int Npartials>
  void assemble(DMDALocalInfo* info, PetscScalar** x, Mat P) const {
    using D = ad::Dual<Npartials>;
    const int dof = s.dof();
    const int ni[flow2d::kSlots] = {0, -1, 1, 0, 0}, nj[flow2d::kSlots] = {0, 0, 0, -1, 1};
    for (PetscInt j = info->ys; j < info->ys + info->ym; ++j)
      for (PetscInt i = info->xs; i < info->xs + info->xm; ++i) {
        auto get = [&](int ii, int jj, int k) { return static_cast<double>(x[jj][ii * dof + k]); };
        const Stencil<D> u = flow2d::load_stencil<D>(s, get, i, j);
        D R[3];
        flow2d::cell_residual(s, i, j, u, R);
        for (int r = 0; r < dof; ++r) {
          for (int k = 0; k < Npartials; ++k)
            if (!std::isfinite(R[r].d[k]))
              R[r].d[k] = 0;  // an overflowing iterate: no NaN into the factorisation
          MatStencil row{};
          row.i = i, row.j = j, row.c = r;
          MatStencil cols[Npartials]{};
          PetscScalar vals[Npartials];
          int n = 0;
          for (int k = 0; k < flow2d::kSlots; ++k) {
            if (!u.present[k]) continue;
            for (int c = 0; c < dof; ++c) {
              cols[n].i = i + ni[k], cols[n].j = j + nj[k], cols[n].c = c;
              double v = R[r].d[k * dof + c];
              if (k == flow2d::C && shift > 0) {
                if (r == 0 && c == 0) v -= shift / velocity_row_scale();
                if (r == dof - 1 && c == 1 && relax_field()) v -= shift;
              }
              vals[n++] = v;
            }
          }
          NLRHEO_PETSC(MatSetValuesStencil(P, 1, &row, n, cols, vals, INSERT_VALUES));
        }
      }
  }

  static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal, PetscReal step, PetscReal fnorm,
                                  SNESConvergedReason* reason, void* ctx) {
    auto* self = static_cast<FlowNewton*>(ctx);
    Vec F;
    PetscCall(SNESGetFunction(snes, &F, nullptr, nullptr));
    PetscReal inf = 0;
    PetscCall(VecNorm(F, NORM_INFINITY, &inf));
    self->last_inf = inf;
    if (self->s.solver.verbose) {
      int rank = 0;
      MPI_Comm_rank(self->comm, &rank);
      if (rank == 0)
        trace("  flow2d {} {:3d}  |R|_inf = {:.3e}  |step|_2 = {:.3e}", self->shift > 0 ? "ptc   " : "newton",
              static_cast<int>(it), static_cast<double>(inf), static_cast<double>(step));
    }
    *reason = SNES_CONVERGED_ITERATING;
    if (!std::isfinite(fnorm)) *reason = SNES_DIVERGED_FNORM_NAN;
    else if (inf <= self->tolerance) *reason = SNES_CONVERGED_FNORM_ABS;
    else if (it >= self->max_iterations) *reason = SNES_DIVERGED_MAX_IT;
    return PETSC_SUCCESS;
  }

  void set_up(bool iterative) {
    NLRHEO_PETSC(DMDACreate2d(comm, DM_BOUNDARY_NONE, DM_BOUNDARY_NONE, DMDA_STENCIL_STAR, s.n_x, s.n_z,
                              PETSC_DECIDE, PETSC_DECIDE, s.dof(), 1, nullptr, nullptr, da.out()));
    NLRHEO_PETSC(DMSetUp(da));
    NLRHEO_PETSC(DMCreateGlobalVector(da, old.out()));
    NLRHEO_PETSC(DMCreateMatrix(da, J.out()));
    NLRHEO_PETSC(MatSetOption(J, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
    NLRHEO_PETSC(SNESCreate(comm, snes.out()));
    NLRHEO_PETSC(SNESSetOptionsPrefix(snes, "flow_"));
    NLRHEO_PETSC(SNESSetDM(snes, da));
    NLRHEO_PETSC(SNESSetType(snes, SNESNEWTONLS));
    NLRHEO_PETSC(DMDASNESSetFunctionLocal(da, INSERT_VALUES, &FlowNewton::residual, this));
    NLRHEO_PETSC(DMDASNESSetJacobianLocal(da, &FlowNewton::jacobian, this));
    NLRHEO_PETSC(SNESSetJacobian(snes, J, J, nullptr, nullptr));
    NLRHEO_PETSC(SNESSetConvergenceTest(snes, &FlowNewton::converged, this, nullptr));
    NLRHEO_PETSC(SNESSetTolerances(snes, 0, 0, 0, 100000, 10000000));
    NLRHEO_PETSC(SNESSetMaxNonlinearStepFailures(snes, 0));
    SNESLineSearch ls;
    NLRHEO_PETSC(SNESGetLineSearch(snes, &ls));
    NLRHEO_PETSC(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
    KSP ksp;
    NLRHEO_PETSC(SNESGetKSP(snes, &ksp));
    PC pc;
    NLRHEO_PETSC(KSPGetPC(ksp, &pc));
    if (iterative) {
      // FGMRES on a multiplicative split by field, BoomerAMG on each field's block (the DMDA's
      // components: v, ln g for NGF). Measured at 256 x 128 (RESULTS.md#coupled-flows): the same 5
      // Newton steps as LU's at 0.65x its time; 0.45x at 512 x 256. FGMRES: the blocks' V-cycles
      // make the preconditioner vary between iterations.
      NLRHEO_PETSC(KSPSetType(ksp, KSPFGMRES));
      NLRHEO_PETSC(KSPSetTolerances(ksp, 1e-6, 1e-50, PETSC_DEFAULT, 500));
      // Eisenstat-Walker forcing terms: -27 % CPU at 512 x 256 (docs/numerics.md#coupled-flows).
      NLRHEO_PETSC(SNESKSPSetUseEW(snes, PETSC_TRUE));
      NLRHEO_PETSC(PCSetType(pc, PCFIELDSPLIT));
      NLRHEO_PETSC(PCFieldSplitSetType(pc, PC_COMPOSITE_MULTIPLICATIVE));
      for (int k = 0; k < s.dof(); ++k) {
        const std::string key = fmt::format("-fieldsplit_{}_pc_type", k);
        PetscBool given = PETSC_FALSE;
        NLRHEO_PETSC(PetscOptionsHasName(nullptr, "flow_", key.c_str(), &given));
        if (!given) NLRHEO_PETSC(PetscOptionsSetValue(nullptr, ("-flow_" + key.substr(1)).c_str(), "hypre"));
      }
      NLRHEO_PETSC(SNESSetFromOptions(snes));
      return;
    }
    NLRHEO_PETSC(KSPSetType(ksp, KSPPREONLY));
    NLRHEO_PETSC(PCSetType(pc, PCLU));
    // MUMPS on any number of ranks (the same factorisation, so 1 and N ranks agree to rounding).
    NLRHEO_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
    // Null-pivot detection (ICNTL(24)): a Newton system that an iterate far from the solution
    // made singular is solved with the null pivots fixed, instead of failing the factorisation
    // (PETSc 3.18 then calls MUMPS's solve phase anyway, which ends in INFOG(1) = -3).
    PetscBool set = PETSC_FALSE;
    NLRHEO_PETSC(PetscOptionsHasName(nullptr, "flow_", "-mat_mumps_icntl_24", &set));
    if (!set) NLRHEO_PETSC(PetscOptionsSetValue(nullptr, "-flow_mat_mumps_icntl_24", "1"));
    NLRHEO_PETSC(SNESSetFromOptions(snes));  // PETSC_OPTIONS with the prefix flow_ may override
  }

  void to_global(const std::vector<double>& full, Vec x) const {
    DMDALocalInfo info;
    NLRHEO_PETSC(DMDAGetLocalInfo(da, &info));
    PetscScalar** a;
    const int dof = s.dof();
    NLRHEO_PETSC(DMDAVecGetArray(da, x, &a));
    for (PetscInt j = info.ys; j < info.ys + info.ym; ++j)
      for (PetscInt i = info.xs; i < info.xs + info.xm; ++i)
        for (int k = 0; k < dof; ++k) a[j][i * dof + k] = full[s.index(i, j) * dof + k];
    NLRHEO_PETSC(DMDAVecRestoreArray(da, x, &a));
  }

  void gather(Vec x, std::vector<double>& full) const { petsc::gather_natural(da, x, full); }

  /// One SNES solve of the current stage from `x` in place; true when it converged.
  bool run(Vec x, int iterations, double tol, int& used) {
    max_iterations = iterations, tolerance = tol;
    error = nullptr;
    try {
      const petsc::SnesOutcome o = petsc::solve_snes(snes, x, error);
      used += static_cast<int>(o.iterations);
      return o.reason > 0;
    } catch (const ExternalError& e) {
      // MUMPS refuses a Newton system that an iterate far from the solution made singular or
      // overflowing: that attempt failed; the caller falls back or reports it. The SNES keeps
      // its last iterate in x.
      PetscInt it = 0;
      SNESGetIterationNumber(snes, &it);
      used += static_cast<int>(it);
      last_failure = e.what();
      if (s.solver.verbose) trace("  flow2d: {}", last_failure);
      return false;
    }
  }
  std::string last_failure;
};

// NGF's parameters that match the gradient law near yield (docs/physics.md#ngf): mu_s = mu_c,
// A = sqrt(nu mu_c), b the slope of mu(I) between 0 and I = 0.01.
NgfParams ngf_analogue(const FlowScene& s) {
  const double mu_c = critical_friction(s.rheology.law), I_ref = 1e-2;
  return {std::sqrt(s.rheology.nu * mu_c), mu_c, (mu_of(s.rheology.law, I_ref) - mu_c) / I_ref};
}

// One grid level: Newton from `guess`; when it fails, pseudo-transient continuation from the same
// guess, then Newton again.
struct LevelOutcome {
  bool converged = false;
  bool pseudo_time = false;
  int newton = 0, pseudo_time_steps = 0, residual_evaluations = 0;
  double residual = 0;
  std::vector<double> x;
  FlowSolution::Worst worst;  ///< where the level's largest residual sits
  const char* linear = "lu";  ///< the Newton steps' linear solve: lu, iterative, iterative->lu
};

constexpr int kStallSteps = 50;  ///< pseudo-time steps without a 1 % fall that end a march

LevelOutcome solve_level_with(const FlowScene& scene, std::vector<double> guess, MPI_Comm comm,
                              int max_pseudo_steps, bool iterative) {
  FlowNewton m(scene, comm);
  m.set_up(iterative);
  LevelOutcome out;
  out.linear = iterative ? "iterative" : "lu";
  petsc::Handle<Vec> x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, x.out()));
  m.to_global(guess, x);
  const double tol = scene.solver.tolerance;
  bool ok = m.run(x, scene.solver.max_iterations, tol, out.newton);
  if (!ok && max_pseudo_steps > 0) {  // 0: a warm start, whose failure goes to the full solve
    // Switched evolution relaxation (Mulder & van Leer): one Newton step of the shifted system
    // per pseudo-time step, dt = 1/shift growing as the steady residual falls (shift_new =
    // shift |R_new|/|R_old|); a step that raises the residual tenfold or overflows is undone
    // with a ten times smaller dt.
    out.pseudo_time = true;
    m.to_global(guess, x);
    petsc::Handle<Vec> F;
    NLRHEO_PETSC(VecDuplicate(x, F.out()));
    auto steady_norm = [&] {
      m.shift = 0;
      m.error = nullptr;
      NLRHEO_PETSC(SNESComputeFunction(m.snes, x, F));
      if (m.error) std::rethrow_exception(m.error);
      PetscReal r = 0;
      NLRHEO_PETSC(VecNorm(F, NORM_INFINITY, &r));
      return static_cast<double>(r);
    };
    double shift = 1.0, r_old = steady_norm();
    // A march whose residual has not fallen 1 % in 50 steps has stalled: measured, stalls of up to
    // 24 steps were followed by progress, none longer (docs/numerics.md#coupled-flows), and a
    // hopeless fine level otherwise spends its whole budget of LU steps.
    double r_best = r_old;
    int best_step = 0;
    for (int step = 0; step < max_pseudo_steps && r_old > 1e-4 && step - best_step < kStallSteps; ++step) {
      NLRHEO_PETSC(VecCopy(x, m.old));
      m.shift = shift;
      m.run(x, 1, 0.0, out.newton);
      const double r = steady_norm();
      if (!std::isfinite(r) || r > 10 * r_old) {
        NLRHEO_PETSC(VecCopy(m.old, x));
        shift *= 10;
        if (shift > 1e12) break;
        continue;
      }
      ++out.pseudo_time_steps;
      shift *= std::clamp(r / r_old, 0.1, 10.0);
      r_old = r;
      if (r < 0.99 * r_best) r_best = r, best_step = step;
    }
    m.shift = 0;
    ok = m.run(x, scene.solver.max_iterations, tol, out.newton);
  }
  out.converged = ok;
  out.residual = m.last_inf;
  out.residual_evaluations = m.residual_evaluations;
  out.x.resize(guess.size());
  m.gather(x, out.x);
  if (!ok) out.worst = flow2d_worst_residual(scene, out.x);
  return out;
}

// One grid level with the linear solve solver.linear asks for. The iterative solve is for fine
// levels, which start from a coarser level's solution: measured, on every level from the built-in
// guess (without pseudo-time) NGF's Newton converged to another root (a shear zone at the inner
// cylinder, r_c 0.23 instead of 17.9, at 112 x 32). It has no pseudo-time (its preconditioner is
// built for the steady Jacobian); when its Newton fails, LU redoes the level from the same guess.
LevelOutcome solve_level(const FlowScene& scene, std::vector<double> guess, MPI_Comm comm,
                         int max_pseudo_steps) {
  const bool iterative =
      scene.solver.linear == FlowLinear::Auto && scene.rheology.is_ngf() && scene.cells() >= kIterativeCells;
  if (!iterative) return solve_level_with(scene, std::move(guess), comm, max_pseudo_steps, false);
  LevelOutcome first = solve_level_with(scene, guess, comm, 0, true);
  if (first.converged) return first;
  LevelOutcome out = solve_level_with(scene, std::move(guess), comm, max_pseudo_steps, false);
  out.newton += first.newton;
  out.residual_evaluations += first.residual_evaluations;
  out.linear = "iterative->lu";
  return out;
}

constexpr double kCoarseTolerance = 1e-6;  ///< max |R| at which a coarse level stops

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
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
  FlowScene previous;
  std::vector<double> guess;
  if (warm != nullptr && warm->size() == scene.cells() * static_cast<std::size_t>(scene.dof())) {
    // Continuation: the fine grid from the neighbouring solution (each cell's unknowns at the same
    // index, on the new scene's grid), no sequencing; measured in docs/sweeps.md#coupled-flows.
    const auto level_start = std::chrono::steady_clock::now();
    LevelOutcome out = solve_level(scene, *warm, comm, 0);
    sol.newton_iterations += out.newton;
    sol.residual_evaluations += out.residual_evaluations;
    sol.residual_norm = out.residual;
    sol.levels.push_back({scene.n_x, scene.n_z, out.newton, 0, out.converged, seconds_since(level_start)});
    sol.levels.back().linear = out.linear;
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
    // above 1e-6 (docs/numerics.md#coupled-flows): it stops there.
    if (level > 0) grid.solver.tolerance = std::max(grid.solver.tolerance, kCoarseTolerance);
    guess = previous.cells() == 0 ? flow2d_initial_guess(grid) : flow2d_prolong(previous, guess, grid);
    // A coarse level only helps: it gets a short pseudo-time budget before it is passed over.
    const auto level_start = std::chrono::steady_clock::now();
    LevelOutcome out = solve_level(grid, std::move(guess), comm, level == 0 ? 300 : 100);
    sol.newton_iterations += out.newton;
    sol.pseudo_time_steps += out.pseudo_time_steps;
    sol.residual_evaluations += out.residual_evaluations;
    if (out.pseudo_time) sol.method = "pseudo_time+newton";
    sol.residual_norm = out.residual;
    sol.levels.push_back(
        {grid.n_x, grid.n_z, out.newton, out.pseudo_time_steps, out.converged, seconds_since(level_start)});
    sol.levels.back().linear = out.linear;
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
    const FlowSolution start = solve_flow2d(ngf, on_world);
    if (start.converged) {
      // NGF's whole state: its velocity, and ln I and ln mu of its stresses (not mu from the
      // gradient law's non-local row, which the second differences of NGF's I would upset).
      std::vector<double> x0(scene.cells() * 3);
      for (std::size_t c = 0; c < scene.cells(); ++c)
        x0[c * 3] = start.unknowns[c * 2], x0[c * 3 + 1] = std::log(start.I[c]),
               x0[c * 3 + 2] = std::log(start.mu[c]);
      const auto level_start = std::chrono::steady_clock::now();
      LevelOutcome out = solve_level(scene, std::move(x0), comm, 300);
      sol.newton_iterations += start.newton_iterations + out.newton;
      sol.pseudo_time_steps += out.pseudo_time_steps;
      sol.residual_norm = out.residual;
      sol.levels.push_back({scene.n_x, scene.n_z, out.newton, out.pseudo_time_steps, out.converged,
                            seconds_since(level_start)});
      sol.levels.back().linear = out.linear;
      sol.method = "ngf+" + std::string(out.pseudo_time ? "pseudo_time+newton" : "newton");
      sol.converged = out.converged;
      sol.worst = out.worst;
      guess = std::move(out.x);
    } else {
      sol.method = "ngf+newton (NGF's own solve failed: " + start.message + ")";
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
      const Stencil<double> u = flow2d::load_stencil<double>(scene, get, i, j);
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
  if (!sol.converged && sol.worst.negative_law_cells > 0)
    sol.message += fmt::format(
        "; the gradient law asks for mu < 0 (nu Laplacian(I)/I > 1) in {} cells, most at {} = {:.3g}, z = "
        "{:.3g}; where the shear rate vanishes at a point (an axis, a corner of two walls at one speed) "
        "the law has no regular solution (docs/physics.md#coupled-flows)",
        sol.worst.negative_law_cells, scene.polar ? "r" : "y", sol.worst.negative_x, sol.worst.negative_z);
  sol.seconds = seconds_since(start);
  return sol;
}

}  // namespace nlrheo
