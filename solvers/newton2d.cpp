#include "nlrheo/solvers/newton2d.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_spgmr.h>

#include <petscdmda.h>
#include <petscsnes.h>

#include "petsc_support.hpp"

namespace nlrheo {

namespace {

/// Levels of geometric multigrid a DMDA direction allows: each coarsening halves the number
/// of intervals (n - 1, or n when periodic), which must stay even and >= 4.
int mg_levels(int n, bool periodic) {
  int m = periodic ? n : n - 1, levels = 1;
  while (m % 2 == 0 && m / 2 >= 4) m /= 2, ++levels;
  return levels;
}

}  // namespace

Preconditioner resolve_preconditioner(const StressField2D& f, Preconditioner choice, bool with_dm) {
  const int levels = std::min(mg_levels(f.n_x, f.periodic_x), mg_levels(f.n_z, f.periodic_z));
  // Measured (benchmarks/RESULTS.md, 64^2 .. 2048^2): MG with Galerkin coarse operators is the
  // cheapest per unknown where the grid coarsens; BoomerAMG is close and takes any grid.
  if (choice == Preconditioner::Auto) choice = (with_dm && levels >= 3) ? Preconditioner::MG : Preconditioner::Hypre;
  if (choice == Preconditioner::MG && (!with_dm || levels < 2)) choice = Preconditioner::Hypre;
  return choice;
}

namespace {

/// Configures `pc` for the 2D Jacobian. `with_dm`: the KSP carries the DMDA (geometric MG possible).
void configure_pc(KSP ksp, const StressField2D& f, Preconditioner choice, bool with_dm, MPI_Comm comm) {
  PC pc;
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  PetscMPIInt size = 1;
  MPI_Comm_size(comm, &size);
  const int levels = std::min(mg_levels(f.n_x, f.periodic_x), mg_levels(f.n_z, f.periodic_z));
  choice = resolve_preconditioner(f, choice, with_dm);
  switch (choice) {
    case Preconditioner::Auto:  // resolved above
    case Preconditioner::GAMG:
      NLRHEO_PETSC(PCSetType(pc, PCGAMG));
      break;
    case Preconditioner::MG:
      NLRHEO_PETSC(PCSetType(pc, PCMG));
      NLRHEO_PETSC(PCMGSetLevels(pc, levels, nullptr));
      // Coarse operators by Galerkin projection of the assembled Jacobian (interpolation from the DMDA).
      NLRHEO_PETSC(PCMGSetGalerkin(pc, PC_MG_GALERKIN_BOTH));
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

// ---- CVODE on a distributed grid ------------------------------------------------------------
// Each rank's owned nodes form a serial N_Vector; the reductions CVODE and SPGMR use are
// replaced by MPI all-reduces over the communicator below (one march at a time per process).
MPI_Comm g_march_comm = MPI_COMM_NULL;
sunindextype g_march_length = 0;

double all_sum(double v) { MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_SUM, g_march_comm); return v; }
double all_max(double v) { MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_MAX, g_march_comm); return v; }
double all_min(double v) { MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_MIN, g_march_comm); return v; }
booleantype all_true(booleantype b) {
  int v = b ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_MIN, g_march_comm);
  return v ? SUNTRUE : SUNFALSE;
}
realtype dot(N_Vector x, N_Vector y) { return all_sum(N_VDotProd_Serial(x, y)); }
realtype maxnorm(N_Vector x) { return all_max(N_VMaxNorm_Serial(x)); }
realtype wrmsnorm(N_Vector x, N_Vector w) {
  return std::sqrt(all_sum(N_VWSqrSumLocal_Serial(x, w)) / static_cast<double>(g_march_length));
}
realtype wrmsnormmask(N_Vector x, N_Vector w, N_Vector id) {
  return std::sqrt(all_sum(N_VWSqrSumMaskLocal_Serial(x, w, id)) / static_cast<double>(g_march_length));
}
realtype vmin(N_Vector x) { return all_min(N_VMin_Serial(x)); }
realtype wl2norm(N_Vector x, N_Vector w) { return std::sqrt(all_sum(N_VWSqrSumLocal_Serial(x, w))); }
realtype l1norm(N_Vector x) { return all_sum(N_VL1Norm_Serial(x)); }
booleantype invtest(N_Vector x, N_Vector z) { return all_true(N_VInvTest_Serial(x, z)); }
booleantype constrmask(N_Vector c, N_Vector x, N_Vector m) { return all_true(N_VConstrMask_Serial(c, x, m)); }
realtype minquotient(N_Vector n, N_Vector d) { return all_min(N_VMinQuotient_Serial(n, d)); }
sunindextype length(N_Vector) { return g_march_length; }

void make_distributed(N_Vector v) {
  auto* o = v->ops;
  o->nvdotprod = dot, o->nvmaxnorm = maxnorm, o->nvwrmsnorm = wrmsnorm, o->nvwrmsnormmask = wrmsnormmask;
  o->nvmin = vmin, o->nvwl2norm = wl2norm, o->nvl1norm = l1norm, o->nvinvtest = invtest;
  o->nvconstrmask = constrmask, o->nvminquotient = minquotient, o->nvgetlength = length;
  // No fused or local-reduction shortcuts that would bypass the all-reduces.
  o->nvdotprodmulti = nullptr, o->nvwrmsnormvectorarray = nullptr, o->nvwrmsnormmaskvectorarray = nullptr;
  o->nvdotprodlocal = nullptr, o->nvmaxnormlocal = nullptr, o->nvminlocal = nullptr, o->nvl1normlocal = nullptr;
  o->nvinvtestlocal = nullptr, o->nvconstrmasklocal = nullptr, o->nvminquotientlocal = nullptr;
  o->nvwsqrsumlocal = nullptr, o->nvwsqrsummasklocal = nullptr, o->nvdotprodmultilocal = nullptr;
}

void check_sun(int flag, const char* call) {
  if (flag < 0) throw ExternalError(fmt::format("SUNDIALS {} failed with flag {}", call, flag));
}

}  // namespace

struct Newton2D::Impl {
  const Discretization2D& disc;
  Solver2DOptions options;
  MPI_Comm comm;
  DM da = nullptr;
  SNES snes = nullptr;
  Mat J = nullptr;
  std::vector<double> history;
  int residual_evaluations = 0;
  double last_inf_norm = 0;
  std::exception_ptr error;  // exceptions never cross the C callbacks

  Impl(const Discretization2D& d, const Solver2DOptions& o, MPI_Comm c) : disc(d), options(o), comm(c) {}

  static Patch2D patch_of(const DMDALocalInfo* info) {
    return Patch2D{info->xs, info->xm, info->ys, info->ym, info->gxs, info->gxm, info->gys, info->gym};
  }

  /// R on the owned patch from a ghosted array (PETSc's [j][i] arrays are contiguous).
  void eval_residual(const DMDALocalInfo* info, PetscScalar** s, PetscScalar** R) const {
    disc.residual(&s[info->gys][info->gxs], patch_of(info), &R[info->ys][info->xs]);
  }

  static PetscErrorCode residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx) {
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

  struct StencilSink final : JacobianSink {
    Mat P;
    void row(const JacobianRow& r) override {
      MatStencil row{}, cols[5]{};
      row.i = r.i, row.j = r.j;
      for (int k = 0; k < r.count; ++k) cols[k].i = r.col_i[k], cols[k].j = r.col_j[k];
      NLRHEO_PETSC(MatSetValuesStencil(P, 1, &row, r.count, cols, r.value, INSERT_VALUES));
    }
  };

  void assemble(const DMDALocalInfo* info, PetscScalar** s, Mat P) const {
    StencilSink sink;
    sink.P = P;
    disc.jacobian(&s[info->gys][info->gxs], patch_of(info), sink);
    NLRHEO_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
    NLRHEO_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
  }

  static PetscErrorCode jacobian(DMDALocalInfo* info, void* s_, Mat, Mat P, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    try {
      self->assemble(info, static_cast<PetscScalar**>(s_), P);
    } catch (...) {
      self->error = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  // The rule shared with 1D: petsc::classify_convergence.
  static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal, PetscReal step_norm, PetscReal fnorm,
                                  SNESConvergedReason* reason, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    PetscReal inf = 0, s_inf = 0;
    PetscCall(petsc::max_norms(snes, &inf, &s_inf));
    self->last_inf_norm = inf;
    self->history.push_back(inf);
    if (self->options.verbose) {
      PetscInt lits = 0;
      PetscCall(SNESGetLinearSolveIterations(snes, &lits));
      PetscCall(PetscPrintf(self->comm, "  newton %3d  |R|_inf = %.3e  |R|_2 = %.3e  krylov (total) %d\n", (int)it,
                            (double)inf, (double)fnorm, (int)lits));
    }
    // The 2D residual is not scaled by h^2/nu the way 1D's is: its scale is 1.
    *reason = petsc::classify_convergence({static_cast<int>(it), inf, fnorm, step_norm, s_inf,
                                           static_cast<double>(self->disc.field().size()), self->options.tolerance,
                                           1.0, self->options.max_iterations});
    return PETSC_SUCCESS;
  }

  void to_global(const std::vector<double>& s, Vec x) const {
    const StressField2D& f = disc.field();
    DMDALocalInfo info;
    NLRHEO_PETSC(DMDAGetLocalInfo(da, &info));
    PetscScalar** a;
    NLRHEO_PETSC(DMDAVecGetArray(da, x, &a));
    for (PetscInt j = info.ys; j < info.ys + info.ym; ++j)
      for (PetscInt i = info.xs; i < info.xs + info.xm; ++i) a[j][i] = s[f.index(i, j)];
    NLRHEO_PETSC(DMDAVecRestoreArray(da, x, &a));
  }

  /// The full grid on every rank, in natural order j * n_x + i.
  void gather(Vec x, std::vector<double>& s) const {
    Vec natural, all;
    VecScatter scatter;
    NLRHEO_PETSC(DMDACreateNaturalVector(da, &natural));
    NLRHEO_PETSC(DMDAGlobalToNaturalBegin(da, x, INSERT_VALUES, natural));
    NLRHEO_PETSC(DMDAGlobalToNaturalEnd(da, x, INSERT_VALUES, natural));
    NLRHEO_PETSC(VecScatterCreateToAll(natural, &scatter, &all));
    NLRHEO_PETSC(VecScatterBegin(scatter, natural, all, INSERT_VALUES, SCATTER_FORWARD));
    NLRHEO_PETSC(VecScatterEnd(scatter, natural, all, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* a;
    NLRHEO_PETSC(VecGetArrayRead(all, &a));
    std::copy(a, a + s.size(), s.begin());
    NLRHEO_PETSC(VecRestoreArrayRead(all, &a));
    VecScatterDestroy(&scatter);
    VecDestroy(&all);
    VecDestroy(&natural);
  }

  // ---- pseudo-time -----------------------------------------------------------------------
  struct March {
    Impl* self = nullptr;
    Vec global = nullptr, local = nullptr, work = nullptr;  // `global` borrows CVODE's arrays
    Mat M = nullptr;
    KSP ksp = nullptr;
    std::exception_ptr error;
    /// CVODE's state y as the ghosted local patch (restore with DMDAVecRestoreArrayRead).
    PetscScalar** ghosted(N_Vector y, DMDALocalInfo* info) {
      NLRHEO_PETSC(VecPlaceArray(global, N_VGetArrayPointer(y)));
      NLRHEO_PETSC(DMGlobalToLocalBegin(self->da, global, INSERT_VALUES, local));
      NLRHEO_PETSC(DMGlobalToLocalEnd(self->da, global, INSERT_VALUES, local));
      NLRHEO_PETSC(VecResetArray(global));
      NLRHEO_PETSC(DMDAGetLocalInfo(self->da, info));
      PetscScalar** s;
      NLRHEO_PETSC(DMDAVecGetArrayRead(self->da, local, &s));
      return s;
    }
    ~March() {
      if (ksp) KSPDestroy(&ksp);
      if (M) MatDestroy(&M);
      if (work) VecDestroy(&work);
      if (local) VecDestroy(&local);
      if (global) VecDestroy(&global);
    }
  };

  static int march_rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
    auto* m = static_cast<March*>(user);
    int bad = 0;
    try {
      Impl& self = *m->self;
      DMDALocalInfo info;
      PetscScalar** s = m->ghosted(y, &info);
      double* f = N_VGetArrayPointer(ydot);
      self.disc.residual(&s[info.gys][info.gxs], patch_of(&info), f);
      NLRHEO_PETSC(DMDAVecRestoreArrayRead(self.da, m->local, &s));
      const double k = self.disc.rate();
      const PetscInt n = info.xm * info.ym;
      for (PetscInt i = 0; i < n; ++i) {
        f[i] *= k;
        if (!std::isfinite(f[i])) bad = 1;
      }
    } catch (...) {
      m->error = std::current_exception();
      bad = 2;
    }
    // Every rank must take the same decision, or CVODE's steps diverge between ranks.
    MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, g_march_comm);
    return bad == 0 ? 0 : bad == 1 ? 1 : -1;  // 1: recoverable, CVODE cuts the step
  }

  // Preconditioner of Newton's matrix I - gamma rate dR/ds, assembled at y.
  static int march_psetup(realtype, N_Vector y, N_Vector, booleantype, booleantype* jcur, realtype gamma, void* user) {
    auto* m = static_cast<March*>(user);
    try {
      Impl& self = *m->self;
      DMDALocalInfo info;
      PetscScalar** s = m->ghosted(y, &info);
      self.assemble(&info, s, m->M);
      NLRHEO_PETSC(DMDAVecRestoreArrayRead(self.da, m->local, &s));
      NLRHEO_PETSC(MatScale(m->M, -gamma * self.disc.rate()));
      NLRHEO_PETSC(MatShift(m->M, 1.0));
      NLRHEO_PETSC(KSPSetOperators(m->ksp, m->M, m->M));
      NLRHEO_PETSC(KSPSetUp(m->ksp));
      *jcur = SUNTRUE;
    } catch (...) {
      m->error = std::current_exception();
      return -1;
    }
    return 0;
  }

  static int march_psolve(realtype, N_Vector, N_Vector, N_Vector r, N_Vector z, realtype, realtype, int, void* user) {
    auto* m = static_cast<March*>(user);
    try {
      NLRHEO_PETSC(VecPlaceArray(m->global, N_VGetArrayPointer(r)));
      NLRHEO_PETSC(VecPlaceArray(m->work, N_VGetArrayPointer(z)));
      NLRHEO_PETSC(KSPSolve(m->ksp, m->global, m->work));
      NLRHEO_PETSC(VecResetArray(m->work));
      NLRHEO_PETSC(VecResetArray(m->global));
    } catch (...) {
      m->error = std::current_exception();
      return -1;
    }
    return 0;
  }
};

Newton2D::Newton2D(const Discretization2D& disc, const Solver2DOptions& options, bool on_world)
    : impl_(std::make_unique<Impl>(disc, options, on_world ? PETSC_COMM_WORLD : PETSC_COMM_SELF)) {
  petsc::ensure_initialized();
  auto& m = *impl_;
  if (on_world) m.comm = PETSC_COMM_WORLD;  // valid only after initialisation
  const StressField2D& f = disc.field();
  const DMBoundaryType bx = f.periodic_x ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE;
  const DMBoundaryType bz = f.periodic_z ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE;
  NLRHEO_PETSC(DMDACreate2d(m.comm, bx, bz, DMDA_STENCIL_STAR, f.n_x, f.n_z, PETSC_DECIDE, PETSC_DECIDE, 1, 1,
                            nullptr, nullptr, &m.da));
  NLRHEO_PETSC(DMSetUp(m.da));
  NLRHEO_PETSC(DMDASetUniformCoordinates(m.da, 0, f.L_x, 0, f.L_z, 0, 0));
  NLRHEO_PETSC(SNESCreate(m.comm, &m.snes));
  NLRHEO_PETSC(SNESSetDM(m.snes, m.da));
  NLRHEO_PETSC(SNESSetType(m.snes, SNESNEWTONLS));
  NLRHEO_PETSC(DMDASNESSetFunctionLocal(m.da, INSERT_VALUES, &Impl::residual, &m));
  NLRHEO_PETSC(DMCreateMatrix(m.da, &m.J));
  NLRHEO_PETSC(SNESSetJacobian(m.snes, m.J, m.J, nullptr, nullptr));
  NLRHEO_PETSC(DMDASNESSetJacobianLocal(m.da, &Impl::jacobian, &m));
  NLRHEO_PETSC(SNESSetConvergenceTest(m.snes, &Impl::converged, &m, nullptr));
  NLRHEO_PETSC(SNESSetTolerances(m.snes, 0, 0, 0, options.max_iterations + 1, 1000000));
  // An inexact linear solve still gives a descent direction: let the line search judge it.
  NLRHEO_PETSC(SNESSetMaxLinearSolveFailures(m.snes, 1000));
  SNESLineSearch ls;
  NLRHEO_PETSC(SNESGetLineSearch(m.snes, &ls));
  NLRHEO_PETSC(SNESLineSearchSetType(ls, SNESLINESEARCHBT));

  KSP ksp;
  NLRHEO_PETSC(SNESGetKSP(m.snes, &ksp));
  NLRHEO_PETSC(KSPSetType(ksp, KSPGMRES));
  NLRHEO_PETSC(KSPGMRESSetRestart(ksp, 100));
  NLRHEO_PETSC(KSPSetTolerances(ksp, options.ksp_rtol, 1e-50, PETSC_DEFAULT, 1000));
  configure_pc(ksp, f, options.preconditioner, true, m.comm);
  NLRHEO_PETSC(SNESSetFromOptions(m.snes));  // PETSC_OPTIONS may override (-snes_test_jacobian, -pc_type ...)
}

Newton2D::~Newton2D() {
  if (!impl_) return;
  if (impl_->J) MatDestroy(&impl_->J);
  if (impl_->snes) SNESDestroy(&impl_->snes);
  if (impl_->da) DMDestroy(&impl_->da);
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
  Vec x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, &x));
  m.to_global(s, x);
  const PetscErrorCode ierr = SNESSolve(m.snes, nullptr, x);
  if (m.error) {
    VecDestroy(&x);
    std::rethrow_exception(m.error);
  }
  NLRHEO_PETSC(ierr);
  Newton2DResult r;
  SNESConvergedReason reason;
  PetscInt its = 0, lits = 0;
  NLRHEO_PETSC(SNESGetConvergedReason(m.snes, &reason));
  NLRHEO_PETSC(SNESGetIterationNumber(m.snes, &its));
  NLRHEO_PETSC(SNESGetLinearSolveIterations(m.snes, &lits));
  r.converged = reason > 0;
  r.reason = SNESConvergedReasons[reason];
  r.iterations = static_cast<int>(its);
  r.linear_iterations = static_cast<int>(lits);
  int evals = m.residual_evaluations;  // per rank: identical on every rank (collective calls)
  r.residual_evaluations = evals;
  r.residual_norm = m.last_inf_norm;
  r.history = m.history;
  m.gather(x, s);
  VecDestroy(&x);
  return r;
}

PseudoTime2DResult Newton2D::march(std::vector<double>& s, double switch_tolerance, double t_max, long max_steps) {
  auto& m = *impl_;
  const StressField2D& f = m.disc.field();
  Impl::March mr;
  mr.self = &m;
  g_march_comm = m.comm;
  g_march_length = static_cast<sunindextype>(f.size());

  Vec x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, &x));
  m.to_global(s, x);
  PetscInt n_local = 0;
  NLRHEO_PETSC(VecGetLocalSize(x, &n_local));
  NLRHEO_PETSC(VecDuplicate(x, &mr.work));
  NLRHEO_PETSC(VecCreateMPIWithArray(m.comm, 1, n_local, PETSC_DECIDE, nullptr, &mr.global));
  NLRHEO_PETSC(DMCreateLocalVector(m.da, &mr.local));
  NLRHEO_PETSC(DMCreateMatrix(m.da, &mr.M));
  NLRHEO_PETSC(KSPCreate(m.comm, &mr.ksp));
  NLRHEO_PETSC(KSPSetType(mr.ksp, KSPPREONLY));  // a fixed linear operator for SPGMR
  configure_pc(mr.ksp, f, m.options.preconditioner, false, m.comm);

  struct Owners {
    SUNContext ctx = nullptr;
    N_Vector y = nullptr;
    SUNLinearSolver LS = nullptr;
    void* mem = nullptr;
    ~Owners() {
      if (mem) CVodeFree(&mem);
      if (LS) SUNLinSolFree(LS);
      if (y) N_VDestroy(y);
      if (ctx) SUNContext_Free(&ctx);
    }
  } cv;
  MPI_Comm comm = m.comm;
  check_sun(SUNContext_Create(&comm, &cv.ctx), "SUNContext_Create");
  cv.y = N_VNew_Serial(static_cast<sunindextype>(n_local), cv.ctx);
  make_distributed(cv.y);
  {
    const PetscScalar* a;
    NLRHEO_PETSC(VecGetArrayRead(x, &a));
    std::copy(a, a + n_local, N_VGetArrayPointer(cv.y));
    NLRHEO_PETSC(VecRestoreArrayRead(x, &a));
  }
  cv.mem = CVodeCreate(CV_BDF, cv.ctx);
  if (!cv.mem) throw ExternalError("CVodeCreate failed");
  check_sun(CVodeInit(cv.mem, &Impl::march_rhs, 0.0, cv.y), "CVodeInit");
  // As in 1D: absolute accuracy in s is what a guess for Newton needs.
  check_sun(CVodeSStolerances(cv.mem, 1e-6, 1e-8), "CVodeSStolerances");
  check_sun(CVodeSetUserData(cv.mem, &mr), "CVodeSetUserData");
  cv.LS = SUNLinSol_SPGMR(cv.y, SUN_PREC_LEFT, 30, cv.ctx);
  check_sun(CVodeSetLinearSolver(cv.mem, cv.LS, nullptr), "CVodeSetLinearSolver");
  check_sun(CVodeSetPreconditioner(cv.mem, &Impl::march_psetup, &Impl::march_psolve), "CVodeSetPreconditioner");
  check_sun(CVodeSetMaxNumSteps(cv.mem, max_steps), "CVodeSetMaxNumSteps");
  check_sun(CVodeSetMaxErrTestFails(cv.mem, 20), "CVodeSetMaxErrTestFails");
  check_sun(CVodeSetMaxConvFails(cv.mem, 50), "CVodeSetMaxConvFails");
  check_sun(CVodeSetInitStep(cv.mem, 1e-6 / m.disc.rate()), "CVodeSetInitStep");

  PseudoTime2DResult res;
  N_Vector rate = N_VClone(cv.y);
  double t = 0, tout = 1e-2, previous_rate = std::numeric_limits<double>::infinity();
  while (true) {
    const int flag = CVode(cv.mem, tout, cv.y, &t, CV_NORMAL);
    if (mr.error) {
      N_VDestroy(rate);
      VecDestroy(&x);
      std::rethrow_exception(mr.error);
    }
    long nst = 0;
    CVodeGetNumSteps(cv.mem, &nst);
    res.steps = nst, res.t = t;
    Impl::march_rhs(t, cv.y, rate, &mr);
    res.rate_norm = N_VMaxNorm(rate);
    if (m.options.verbose)
      PetscPrintf(m.comm, "  pseudo-time t = %.3e  steps = %ld  max|ds/dt| = %.3e\n", t, nst, res.rate_norm);
    if (flag < 0) {
      res.message = fmt::format("CVODE stopped at t = {:.3e} with flag {} ({})", t, flag, CVodeGetReturnFlagName(flag));
      break;
    }
    if (res.rate_norm <= switch_tolerance) {
      res.reached = true;
      res.message = fmt::format("steady to {:.1e} at t = {:.3e} after {} steps", res.rate_norm, t, nst);
      break;
    }
    // The integrator's own accuracy (1e-6 in s) puts a floor under max|ds/dt| of ~rate * 1e-6:
    // once the rate stops falling below 1e-3, the march has done its job (Newton's basin).
    if (res.rate_norm < 1e-3 && res.rate_norm > 0.5 * previous_rate) {
      res.reached = true;
      res.message = fmt::format("steady to the integrator's accuracy (max|ds/dt| = {:.1e}) at t = {:.3e} after {} steps",
                                res.rate_norm, t, nst);
      break;
    }
    previous_rate = res.rate_norm;
    if (tout >= t_max) {
      res.message = fmt::format("not steady at t_max = {:.3e} (max|ds/dt| = {:.3e})", t, res.rate_norm);
      break;
    }
    tout = std::min(tout * 4, t_max);
  }
  N_VDestroy(rate);
  {
    const double* y = N_VGetArrayPointer(cv.y);
    int finite = 1;
    for (PetscInt i = 0; i < n_local; ++i) finite = finite && std::isfinite(y[i]);
    MPI_Allreduce(MPI_IN_PLACE, &finite, 1, MPI_INT, MPI_MIN, m.comm);
    if (finite) {
      PetscScalar* a;
      NLRHEO_PETSC(VecGetArray(x, &a));
      std::copy(y, y + n_local, a);
      NLRHEO_PETSC(VecRestoreArray(x, &a));
      m.gather(x, s);
    }
  }
  VecDestroy(&x);
  g_march_comm = MPI_COMM_NULL;
  return res;
}

}  // namespace nlrheo

namespace nlrheo {

double Newton2D::integrate_gradient(const std::vector<double>& gx, const std::vector<double>& gz, std::vector<double>& u) {
  auto& m = *impl_;
  const StressField2D& f = m.disc.field();
  const double wx = 1 / (f.h_x * f.h_x), wz = 1 / (f.h_z * f.h_z);
  auto wrap = [](int i, int n) { return (i + n) % n; };
  // Oriented edge a -> b along x (b = a + 1) or z: d = h * average of the gradient component.
  auto dx = [&](int i, int j) { return f.h_x * 0.5 * (gx[f.index(i, j)] + gx[f.index(wrap(i + 1, f.n_x), j)]); };
  auto dz = [&](int i, int j) { return f.h_z * 0.5 * (gz[f.index(i, j)] + gz[f.index(i, wrap(j + 1, f.n_z))]); };
  const bool has_e_edge_at_end = f.periodic_x, has_n_edge_at_end = f.periodic_z;

  Mat A;
  Vec b, x;
  NLRHEO_PETSC(DMCreateMatrix(m.da, &A));
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, &b));
  NLRHEO_PETSC(VecDuplicate(b, &x));
  DMDALocalInfo info;
  NLRHEO_PETSC(DMDAGetLocalInfo(m.da, &info));
  PetscScalar** rhs;
  NLRHEO_PETSC(DMDAVecGetArray(m.da, b, &rhs));
  for (int j = info.ys; j < info.ys + info.ym; ++j)
    for (int i = info.xs; i < info.xs + info.xm; ++i) {
      MatStencil row{}, cols[5]{};
      PetscScalar vals[5];
      int k = 0;
      double diag = 0, r = 0;
      row.i = i, row.j = j;
      auto edge = [&](int ci, int cj, double w, double d_ab) {
        cols[k].i = ci, cols[k].j = cj, vals[k++] = -w;
        diag += w;
        r -= w * d_ab;
      };
      if (i + 1 < f.n_x || has_e_edge_at_end) edge(i + 1, j, wx, dx(i, j));
      if (i > 0 || has_e_edge_at_end) edge(i - 1, j, wx, -dx(wrap(i - 1, f.n_x), j));
      if (j + 1 < f.n_z || has_n_edge_at_end) edge(i, j + 1, wz, dz(i, j));
      if (j > 0 || has_n_edge_at_end) edge(i, j - 1, wz, -dz(i, wrap(j - 1, f.n_z)));
      cols[k].i = i, cols[k].j = j, vals[k++] = diag;
      NLRHEO_PETSC(MatSetValuesStencil(A, 1, &row, k, cols, vals, INSERT_VALUES));
      rhs[j][i] = r;
    }
  NLRHEO_PETSC(DMDAVecRestoreArray(m.da, b, &rhs));
  NLRHEO_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
  NLRHEO_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  MatNullSpace constants;
  NLRHEO_PETSC(MatNullSpaceCreate(m.comm, PETSC_TRUE, 0, nullptr, &constants));
  NLRHEO_PETSC(MatSetNullSpace(A, constants));
  NLRHEO_PETSC(MatNullSpaceRemove(constants, b));  // the normal equations are consistent; round-off is not
  KSP ksp;
  PC pc;
  NLRHEO_PETSC(KSPCreate(m.comm, &ksp));
  NLRHEO_PETSC(KSPSetOperators(ksp, A, A));
  NLRHEO_PETSC(KSPSetType(ksp, KSPCG));
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  NLRHEO_PETSC(PCSetType(pc, PCGAMG));
  NLRHEO_PETSC(KSPSetTolerances(ksp, 1e-12, 1e-300, PETSC_DEFAULT, 2000));
  NLRHEO_PETSC(KSPSolve(ksp, b, x));
  NLRHEO_PETSC(MatNullSpaceRemove(constants, x));  // zero mean
  u.assign(f.size(), 0.0);
  m.gather(x, u);
  KSPDestroy(&ksp);
  MatNullSpaceDestroy(&constants);
  VecDestroy(&x);
  VecDestroy(&b);
  MatDestroy(&A);

  // Mismatch on the full grid (every rank has it).
  double num = 0, den = 0;
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const std::size_t a = f.index(i, j);
      den += gx[a] * gx[a] + gz[a] * gz[a];
      if (i + 1 < f.n_x || has_e_edge_at_end) {
        const double e = (u[f.index(wrap(i + 1, f.n_x), j)] - u[a] - dx(i, j)) / f.h_x;
        num += e * e;
      }
      if (j + 1 < f.n_z || has_n_edge_at_end) {
        const double e = (u[f.index(i, wrap(j + 1, f.n_z))] - u[a] - dz(i, j)) / f.h_z;
        num += e * e;
      }
    }
  return den > 0 ? std::sqrt(num / den) : 0.0;
}

}  // namespace nlrheo
