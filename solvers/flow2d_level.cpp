// One grid level of the coupled anti-plane solve on PETSc: the DMDA (dof unknowns per cell, star
// stencil of width 1), the residual and exact Jacobian callbacks over each rank's cells
// (flow2d_residual.hpp), Newton with a line search and a direct or iterative solve per step, and
// pseudo-transient continuation when Newton needs a basin (docs/numerics.md#coupled-flows).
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

namespace flow2d {

namespace {

using flow2d::Stencil;

/// FGMRES iterations of a Newton step beyond which the lagged preconditioner is rebuilt.
constexpr PetscInt kRebuildIterations = 60;
/// max |R| below which an iterative level's next Newton step keeps the last Jacobian (measured:
/// docs/numerics.md#coupled-flows).
constexpr double kChordResidual = 1e-6;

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
  bool lagged = false;  ///< the preconditioner is kept across Newton steps (iterative levels)
  int preconditioner_builds = 0;
  bool chord_taken = false;  ///< the level's one chord step was taken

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
    bool rebuild = false;
    if (self->lagged && it > 0) {
      // The lagged preconditioner (set_up) is rebuilt at the next step once it has made a
      // linear solve long: the Jacobian has moved away from the one it was built on.
      KSP ksp;
      PetscInt its = 0;
      PetscCall(SNESGetKSP(snes, &ksp));
      PetscCall(KSPGetIterationNumber(ksp, &its));
      rebuild = its > kRebuildIterations;
    }
    *reason = SNES_CONVERGED_ITERATING;
    if (!std::isfinite(fnorm)) *reason = SNES_DIVERGED_FNORM_NAN;
    else if (inf <= self->tolerance) *reason = SNES_CONVERGED_FNORM_ABS;
    else if (it >= self->max_iterations) *reason = SNES_DIVERGED_MAX_IT;
    if (self->lagged && *reason == SNES_CONVERGED_ITERATING) {
      // A chord step: once max|R| <= kChordResidual, the next step keeps the last Jacobian (its
      // error is then of the order of that step's, so one chord step still lands below the
      // tolerance), once per level; any later step takes a fresh one. Not when the
      // preconditioner is to be rebuilt (below): SNES rebuilds it only with a fresh Jacobian.
      const bool chord = inf <= kChordResidual && !self->chord_taken && !rebuild;
      self->chord_taken = self->chord_taken || chord;
      PetscCall(SNESSetLagJacobian(snes, chord ? -1 : 1));
    }
    if (self->lagged && (it == 0 || rebuild) && *reason == SNES_CONVERGED_ITERATING) {
      ++self->preconditioner_builds;  // the first step builds it; -2: once more at the next step
      if (rebuild) PetscCall(SNESSetLagPreconditioner(snes, -2));
    }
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
      // The preconditioner is built on the level's first Jacobian and kept (FGMRES takes it
      // against each step's own Jacobian), rebuilt only after a long linear solve (converged):
      // the split's sub-matrices and two BoomerAMG set-ups per Newton step cost more than the
      // few extra iterations (docs/numerics.md#coupled-flows).
      NLRHEO_PETSC(SNESSetLagPreconditioner(snes, -1));
      lagged = true;
      NLRHEO_PETSC(PCSetType(pc, PCFIELDSPLIT));
      NLRHEO_PETSC(PCFieldSplitSetType(pc, PC_COMPOSITE_MULTIPLICATIVE));
      // BoomerAMG with one level of aggressive coarsening: cheaper set-ups (one per field and
      // Newton step) and V-cycles (operator complexity 2.2 instead of ~3) for a few more
      // iterations; measured -12 % CPU at 512 x 256 (docs/numerics.md#coupled-flows).
      // PETSC_OPTIONS with the prefix flow_fieldsplit_<k>_ may override either.
      for (int k = 0; k < s.dof(); ++k)
        for (const auto& [name, value] :
             {std::pair<const char*, const char*>{"pc_type", "hypre"}, {"pc_hypre_boomeramg_agg_nl", "1"}}) {
          const std::string key = fmt::format("-fieldsplit_{}_{}", k, name);
          PetscBool given = PETSC_FALSE;
          NLRHEO_PETSC(PetscOptionsHasName(nullptr, "flow_", key.c_str(), &given));
          if (!given) NLRHEO_PETSC(PetscOptionsSetValue(nullptr, ("-flow_" + key.substr(1)).c_str(), value));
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
  out.preconditioner_builds = m.preconditioner_builds;
  out.x.resize(guess.size());
  m.gather(x, out.x);
  if (!ok) out.worst = flow2d_worst_residual(scene, out.x);
  return out;
}

}  // namespace

// One grid level with the linear solve solver.linear asks for. The iterative solve is for fine
// levels, which start from a coarser level's solution: measured, on every level from the built-in
// guess (without pseudo-time) NGF's Newton converged to another root (a shear zone at the inner
// cylinder, r_c 0.23 instead of 17.9, at 112 x 32). It has no pseudo-time (its preconditioner is
// built for the steady Jacobian); when its Newton fails, LU redoes the level from the same guess.
LevelOutcome solve_flow_level(const FlowScene& scene, std::vector<double> guess, MPI_Comm comm,
                              int max_pseudo_steps) {
  const bool iterative =
      scene.solver.linear == FlowLinear::Auto && scene.rheology.is_ngf() && scene.cells() >= kIterativeCells;
  if (!iterative) return solve_level_with(scene, std::move(guess), comm, max_pseudo_steps, false);
  LevelOutcome first = solve_level_with(scene, guess, comm, 0, true);
  if (first.converged) return first;
  LevelOutcome out = solve_level_with(scene, std::move(guess), comm, max_pseudo_steps, false);
  out.newton += first.newton;
  out.residual_evaluations += first.residual_evaluations;
  out.preconditioner_builds += first.preconditioner_builds;
  out.linear = "iterative->lu";
  return out;
}

}  // namespace flow2d

}  // namespace nlrheo
