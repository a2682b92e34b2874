// Newton2D's set-up of the PETSc SNES on the 2D DMDA, its callbacks and the Newton solve.
// The pseudo-time march is in newton2d_march.cpp, the gradient integration in
// newton2d_gradient.cpp.
#include "nlrheo/solvers/newton2d.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>

#include <fmt/format.h>

#include <petscdmda.h>
#include <petscsnes.h>

#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/grid_sequence2d.hpp"

#include "newton2d_impl.hpp"

namespace nlrheo {

void configure_pc(KSP ksp, const StressField2D& f, Preconditioner choice, bool with_dm, MPI_Comm comm) {
  PC pc;
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  PetscMPIInt size = 1;
  MPI_Comm_size(comm, &size);
  const int levels = multigrid_levels(f);
  choice = resolve_preconditioner(f, choice, with_dm);
  switch (choice) {
    case Preconditioner::Auto:  // resolved above
    case Preconditioner::GAMG: NLRHEO_PETSC(PCSetType(pc, PCGAMG)); break;
    case Preconditioner::MG:
      NLRHEO_PETSC(PCSetType(pc, PCMG));
      NLRHEO_PETSC(PCMGSetLevels(pc, levels, nullptr));
      // Coarse operators by Galerkin projection of the assembled Jacobian (interpolation from the DMDA).
      NLRHEO_PETSC(PCMGSetGalerkin(pc, PC_MG_GALERKIN_BOTH));
      // One forward Gauss-Seidel sweep per level on the way down and up, instead of PETSc's Chebyshev/SOR
      // whose eigenvalue estimates were 40 % of a Newton step's set-up; the V-cycle needs more
      // GMRES iterations but costs ~2x less per Newton step (benchmarks/RESULTS.md#solver2d).
      for (int l = 1; l < levels; ++l) {
        KSP smoother;
        PC smoother_pc;
        NLRHEO_PETSC(PCMGGetSmoother(pc, l, &smoother));
        NLRHEO_PETSC(KSPSetType(smoother, KSPRICHARDSON));
        NLRHEO_PETSC(KSPSetTolerances(smoother, PETSC_DEFAULT, PETSC_DEFAULT, PETSC_DEFAULT, 1));
        NLRHEO_PETSC(KSPGetPC(smoother, &smoother_pc));
        NLRHEO_PETSC(PCSetType(smoother_pc, PCSOR));
        NLRHEO_PETSC(PCSORSetSymmetric(smoother_pc, SOR_LOCAL_FORWARD_SWEEP));  // per rank in parallel
      }
      break;
    case Preconditioner::Hypre:
      NLRHEO_PETSC(PCSetType(pc, PCHYPRE));
      NLRHEO_PETSC(PCHYPRESetType(pc, "boomeramg"));
      break;
    case Preconditioner::ILU:
      if (size == 1) {
        NLRHEO_PETSC(PCSetType(pc, PCILU));
      } else {
        NLRHEO_PETSC(PCSetType(pc, PCBJACOBI));  // ILU(0) per rank
      }
      break;
    case Preconditioner::LU:
      NLRHEO_PETSC(PCSetType(pc, PCLU));
      if (size > 1) NLRHEO_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
      break;
  }
}

namespace {
// SNES's Jacobian callback sends each row of the 5-point stencil here.
struct StencilSink final : JacobianSink {
  Mat P;
  void row(const JacobianRow& r) override {
    MatStencil row{}, cols[5]{};
    row.i = r.i, row.j = r.j;
    for (int k = 0; k < r.count; ++k) cols[k].i = r.col_i[k], cols[k].j = r.col_j[k];
    NLRHEO_PETSC(MatSetValuesStencil(P, 1, &row, r.count, cols, r.value, INSERT_VALUES));
  }
};

}  // namespace

PetscErrorCode Newton2D::Impl::residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx) {
  auto* self = static_cast<Impl*>(ctx);
  try {
    auto** R = static_cast<PetscScalar**>(R_);
    self->eval_residual(info, static_cast<PetscScalar**>(s_), R);
    ++self->residual_evaluations;
    const PetscScalar* r = &R[info->ys][info->xs];
    for (PetscInt k = 0; k < info->xm * info->ym; ++k)
      if (!std::isfinite(r[k])) {
        // A trial step overflowed exp(): the line search backs off (collective in PETSc).
        SNESSetFunctionDomainError(self->snes);
        break;
      }
  } catch (...) {
    self->error = std::current_exception();
    return PETSC_ERR_LIB;
  }
  return PETSC_SUCCESS;
}

const Discretization2D& Newton2D::Impl::disc_on(const DMDALocalInfo* info) {
  if (info->mx == n_x && info->my == n_z) return *disc;
  for (const auto& d : level_discs)
    if (d->field().n_x == info->mx && d->field().n_z == info->my) return *d;
  // The coarse DMDAs halve both directions together (multigrid_levels); PCMG asks for them
  // coarsest first, so the chain is made down to the one asked for.
  for (;;) {
    const StressField2D& from = level_fields.empty() ? disc->field() : *level_fields.back();
    if (from.n_x <= info->mx || from.n_z <= info->my)
      throw std::logic_error(
          fmt::format("Newton2D: no halving of the {} x {} grid gives the {} x {} multigrid level", n_x, n_z,
                      info->mx, info->my));
    level_fields.push_back(std::make_unique<StressField2D>(halve_field(from, true, true)));
    level_discs.push_back(disc->on_field(*level_fields.back()));
    if (level_fields.back()->n_x == info->mx && level_fields.back()->n_z == info->my) break;
  }
  return *level_discs.back();
}

PetscErrorCode Newton2D::Impl::jacobian(DMDALocalInfo* info, void* s_, Mat, Mat P, void* ctx) {
  auto* self = static_cast<Impl*>(ctx);
  try {
    self->assemble(info, static_cast<PetscScalar**>(s_), P);
  } catch (...) {
    self->error = std::current_exception();
    return PETSC_ERR_LIB;
  }
  return PETSC_SUCCESS;
}

// Before each Newton step. The convergence test asks for max|R| <= tolerance and a small last
// step; when an iterate already meets the first, the step left only checks the second (and
// lowers max|R| further): it is solved on the last Jacobian and its preconditioner, which skips
// an assembly and a multigrid set-up (docs/numerics.md#certifying-step). The linear tolerance
// stays ksp_rtol, so the step is as exact as any other. One that turns out large is followed by
// a full Newton step.
PetscErrorCode Newton2D::Impl::update(SNES snes, PetscInt) {
  Impl* self = nullptr;
  PetscCall(SNESGetApplicationContext(snes, &self));
  // history holds max|R| of every iterate so far: two or more means this solve made a Jacobian.
  const bool certify = self->options.certifying_step && !self->certifying && self->history.size() >= 2 &&
                       self->last_inf_norm <= self->options.tolerance;
  if (certify == self->certifying) return PETSC_SUCCESS;
  if (certify) ++self->certifying_steps;
  return self->set_certifying(certify);
}

PetscErrorCode Newton2D::Impl::set_certifying(bool on) {
  certifying = on;
  // Lag -1: SNES keeps the last Jacobian, and the KSP, whose operator is then unchanged, its
  // preconditioner.
  PetscCall(SNESSetLagJacobian(snes, on ? -1 : 1));
  return PETSC_SUCCESS;
}

// The rule shared with 1D: petsc::classify_convergence.
PetscErrorCode Newton2D::Impl::converged(SNES snes, PetscInt it, PetscReal, PetscReal step_norm,
                                         PetscReal fnorm, SNESConvergedReason* reason, void* ctx) {
  auto* self = static_cast<Impl*>(ctx);
  PetscReal inf = 0, s_inf = 0;
  PetscCall(petsc::max_norms(snes, &inf, &s_inf));
  self->last_inf_norm = inf;
  self->history.push_back(inf);
  if (self->options.verbose) {
    PetscInt lits = 0;
    PetscCall(SNESGetLinearSolveIterations(snes, &lits));
    int rank = 0;
    MPI_Comm_rank(self->comm, &rank);
    if (rank == 0)  // one trace line per iteration, from the communicator's first rank
      trace("  newton {:3d}  |R|_inf = {:.3e}  |R|_2 = {:.3e}  step {:.3e}  krylov (total) {}",
            static_cast<int>(it), static_cast<double>(inf), static_cast<double>(fnorm),
            static_cast<double>(step_norm), static_cast<int>(lits));
  }
  // The 2D residual is not scaled by h^2/nu the way 1D's is: its scale is 1.
  *reason = petsc::classify_convergence(
      {static_cast<int>(it), inf, fnorm, step_norm, s_inf, static_cast<double>(self->disc->field().size()),
       self->options.tolerance, 1.0, self->options.max_iterations, self->options.max_final_step});
  return PETSC_SUCCESS;
}

void Newton2D::Impl::assemble(const DMDALocalInfo* info, PetscScalar** s, Mat P) {
  StencilSink sink;
  sink.P = P;
  disc_on(info).jacobian(&s[info->gys][info->gxs], patch_of(info), sink);
  NLRHEO_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
  NLRHEO_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
}

void Newton2D::Impl::to_global(const std::vector<double>& s, Vec x) const {
  const StressField2D& f = disc->field();
  DMDALocalInfo info;
  NLRHEO_PETSC(DMDAGetLocalInfo(da, &info));
  PetscScalar** a;
  NLRHEO_PETSC(DMDAVecGetArray(da, x, &a));
  for (PetscInt j = info.ys; j < info.ys + info.ym; ++j)
    for (PetscInt i = info.xs; i < info.xs + info.xm; ++i) a[j][i] = s[f.index(i, j)];
  NLRHEO_PETSC(DMDAVecRestoreArray(da, x, &a));
}

void Newton2D::Impl::gather(Vec x, std::vector<double>& s) { petsc::gather_natural(da, x, s, gathered); }

Newton2D::Newton2D(const Discretization2D& disc, const Solver2DOptions& options, bool on_world)
    : impl_(std::make_unique<Impl>(disc, options, on_world)) {
  petsc::ensure_initialized();
  auto& m = *impl_;
  if (on_world) m.comm = PETSC_COMM_WORLD;  // valid only after initialisation
  const StressField2D& f = disc.field();
  const DMBoundaryType bx = f.periodic_x ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE;
  const DMBoundaryType bz = f.periodic_z ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE;
  NLRHEO_PETSC(DMDACreate2d(m.comm, bx, bz, DMDA_STENCIL_STAR, f.n_x, f.n_z, PETSC_DECIDE, PETSC_DECIDE, 1, 1,
                            nullptr, nullptr, m.da.out()));
  NLRHEO_PETSC(DMSetUp(m.da));
  NLRHEO_PETSC(DMDASetUniformCoordinates(m.da, 0, f.L_x, 0, f.L_z, 0, 0));
  petsc::create_dmda_newton(m.comm, m.da, {&Impl::residual, &Impl::jacobian, &Impl::converged, &m},
                            options.max_iterations + 1, 1000000, m.snes.out(), m.J.out());
  NLRHEO_PETSC(SNESSetApplicationContext(m.snes, &m));
  NLRHEO_PETSC(SNESSetUpdate(m.snes, &Impl::update));
  // An inexact linear solve still gives a descent direction: let the line search judge it.
  NLRHEO_PETSC(SNESSetMaxLinearSolveFailures(m.snes, 1000));

  KSP ksp;
  NLRHEO_PETSC(SNESGetKSP(m.snes, &ksp));
  NLRHEO_PETSC(KSPSetType(ksp, KSPGMRES));
  NLRHEO_PETSC(KSPGMRESSetRestart(ksp, 100));
  // Right preconditioning: GMRES then stops on the true residual, so ksp_rtol is the reduction
  // the Newton step gets. With left, the preconditioned norm fell 1e-5 while the true one fell
  // 2e-3, and a sweep's warm start took 3 Newton steps instead of 2 (docs/numerics.md#grid-sequencing).
  NLRHEO_PETSC(KSPSetPCSide(ksp, PC_RIGHT));
  NLRHEO_PETSC(KSPSetTolerances(ksp, options.ksp_rtol, 1e-50, PETSC_DEFAULT, 1000));
  configure_pc(ksp, f, options.preconditioner, true, m.comm);
  PC pc;
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  PetscBool is_mg = PETSC_FALSE;
  NLRHEO_PETSC(PetscObjectTypeCompare(reinterpret_cast<PetscObject>(pc), PCMG, &is_mg));
  // Rediscretised: PCMG makes each coarse level's operator through the KSP's DM, which SNES
  // answers with the Jacobian callback at the iterate injected onto that DMDA; disc_on picks
  // that grid's discretisation. Auto takes it on more than one rank, where PETSc's parallel
  // PtAP made a cold 1024^2 solve 1.26x slower; on one rank the two cost the same cold and
  // Galerkin's warm solve is 5 % cheaper (docs/numerics.md#coarse-operators).
  using CO = Solver2DOptions::CoarseOperators;
  const bool rediscretise =
      options.coarse_operators == CO::Rediscretised || (options.coarse_operators == CO::Auto && ranks() > 1);
  if (is_mg && rediscretise) NLRHEO_PETSC(PCMGSetGalerkin(pc, PC_MG_GALERKIN_NONE));
  NLRHEO_PETSC(SNESSetFromOptions(m.snes));  // PETSC_OPTIONS may override (-snes_test_jacobian, -pc_type ...)
}

Newton2D::~Newton2D() = default;  // the handles in Impl destroy J, the SNES and the DMDA

bool Newton2D::fits(const StressField2D& field, const Solver2DOptions& options, bool on_world) const {
  return impl_->same_grid(field) && options == impl_->options && on_world == impl_->on_world;
}

void Newton2D::rebind(const Discretization2D& disc) {
  if (!impl_->same_grid(disc.field()))
    throw std::logic_error(fmt::format("Newton2D::rebind: a {} x {} discretisation on a {} x {} DMDA",
                                       disc.field().n_x, disc.field().n_z, impl_->n_x, impl_->n_z));
  // The callbacks read the discretisation through this pointer; the SNES, its Jacobian and the
  // multigrid hierarchy stay (the next PCSetUp recomputes the Galerkin operators,
  // docs/numerics.md#solver-context).
  impl_->disc = &disc;
  impl_->level_discs.clear(), impl_->level_fields.clear();  // the levels of the last field
}

int Newton2D::ranks() const {
  PetscMPIInt size = 1;
  MPI_Comm_size(impl_->comm, &size);
  return size;
}

Newton2DResult Newton2D::solve(std::vector<double>& s) {
  auto& m = *impl_;
  m.residual_evaluations = 0;
  m.error = nullptr;
  m.history.clear();
  m.certifying_steps = 0;
  if (m.certifying) NLRHEO_PETSC(m.set_certifying(false));  // a solve starts with a full step
  petsc::Handle<Vec> x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, x.out()));
  m.to_global(s, x);
  const petsc::SnesOutcome o = petsc::solve_snes(m.snes, x, m.error);
  if (m.certifying) NLRHEO_PETSC(m.set_certifying(false));
  Newton2DResult r;
  PetscInt lits = 0;
  NLRHEO_PETSC(SNESGetLinearSolveIterations(m.snes, &lits));
  r.converged = o.reason > 0;
  r.reason = SNESConvergedReasons[o.reason];
  r.iterations = static_cast<int>(o.iterations);
  r.linear_iterations = static_cast<int>(lits);
  int evals = m.residual_evaluations;  // per rank: identical on every rank (collective calls)
  r.residual_evaluations = evals;
  r.residual_norm = m.last_inf_norm;
  r.certifying_steps = m.certifying_steps;
  r.history = m.history;
  m.gather(x, s);
  return r;
}

}  // namespace nlrheo
