// Newton2D's pseudo-time fallback: SUNDIALS CVODE (BDF, SPGMR) marches ds/dt = rate R(s) on the
// DMDA of the Newton solve. Each rank's owned nodes form a parallel N_Vector (nvecparallel): its
// reductions are MPI all-reduces over the solver's communicator, which the vector itself
// carries, so several marches may run at once on different communicators.
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

// PETSc's headers first: they include mpi.h with OpenMPI's C++ bindings switched off (the
// program links the C API only), before nvector_parallel.h includes it.
#include "newton2d_impl.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_parallel.h>
#include <sunlinsol/sunlinsol_spgmr.h>

#include "nlrheo/core/trace.hpp"

#include "sundials_support.hpp"

namespace nlrheo {

struct Newton2D::Impl::March {
  Impl* self = nullptr;
  // Declared in creation order (destroyed in reverse). `global` borrows CVODE's arrays.
  petsc::Handle<Vec> global, local, work;
  petsc::Handle<Mat> M;
  petsc::Handle<KSP> ksp;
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

  static int rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
    auto* m = static_cast<March*>(user);
    int bad = 0;
    try {
      Impl& self = *m->self;
      DMDALocalInfo info;
      PetscScalar** s = m->ghosted(y, &info);
      double* f = N_VGetArrayPointer(ydot);
      self.disc->residual(&s[info.gys][info.gxs], patch_of(&info), f);
      NLRHEO_PETSC(DMDAVecRestoreArrayRead(self.da, m->local, &s));
      const double k = self.disc->rate();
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
    MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, m->self->comm);
    return bad == 0 ? 0 : bad == 1 ? 1 : -1;  // 1: recoverable, CVODE cuts the step
  }

  // Preconditioner of Newton's matrix I - gamma rate dR/ds, assembled at y.
  static int psetup(realtype, N_Vector y, N_Vector, booleantype, booleantype* jcur, realtype gamma,
                    void* user) {
    auto* m = static_cast<March*>(user);
    try {
      Impl& self = *m->self;
      DMDALocalInfo info;
      PetscScalar** s = m->ghosted(y, &info);
      self.assemble(&info, s, m->M);
      NLRHEO_PETSC(DMDAVecRestoreArrayRead(self.da, m->local, &s));
      NLRHEO_PETSC(MatScale(m->M, -gamma * self.disc->rate()));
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

  static int psolve(realtype, N_Vector, N_Vector, N_Vector r, N_Vector z, realtype, realtype, int,
                    void* user) {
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

PseudoTime2DResult Newton2D::march(std::vector<double>& s, double switch_tolerance, double t_max,
                                   long max_steps) {
  auto& m = *impl_;
  const StressField2D& f = m.disc->field();
  Impl::March mr;
  mr.self = &m;

  petsc::Handle<Vec> x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, x.out()));
  m.to_global(s, x);
  PetscInt n_local = 0;
  NLRHEO_PETSC(VecGetLocalSize(x, &n_local));
  NLRHEO_PETSC(VecDuplicate(x, mr.work.out()));
  NLRHEO_PETSC(VecCreateMPIWithArray(m.comm, 1, n_local, PETSC_DECIDE, nullptr, mr.global.out()));
  NLRHEO_PETSC(DMCreateLocalVector(m.da, mr.local.out()));
  NLRHEO_PETSC(DMCreateMatrix(m.da, mr.M.out()));
  NLRHEO_PETSC(KSPCreate(m.comm, mr.ksp.out()));
  NLRHEO_PETSC(KSPSetType(mr.ksp, KSPPREONLY));  // a fixed linear operator for SPGMR
  configure_pc(mr.ksp, f, m.options.preconditioner, false, m.comm);

  MPI_Comm comm = m.comm;
  // Declared in creation order: freed in reverse, the context last.
  sundials::Context ctx(sundials::make_context(&comm));
  sundials::Vector y(
      N_VNew_Parallel(comm, static_cast<sunindextype>(n_local), static_cast<sunindextype>(f.size()), ctx));
  if (!y) throw ExternalError("N_VNew_Parallel failed");
  {
    const PetscScalar* a;
    NLRHEO_PETSC(VecGetArrayRead(x, &a));
    std::copy(a, a + n_local, N_VGetArrayPointer(y));
    NLRHEO_PETSC(VecRestoreArrayRead(x, &a));
  }
  sundials::LinearSolver LS;
  sundials::CvodeMemory mem(sundials::make_cvode_bdf(ctx));
  sundials::check(CVodeInit(mem, &Impl::March::rhs, 0.0, y), "CVodeInit");
  // As in 1D: absolute accuracy in s is what a guess for Newton needs.
  sundials::check(CVodeSStolerances(mem, 1e-6, 1e-8), "CVodeSStolerances");
  sundials::check(CVodeSetUserData(mem, &mr), "CVodeSetUserData");
  LS.reset(SUNLinSol_SPGMR(y, SUN_PREC_LEFT, 30, ctx));
  sundials::check(CVodeSetLinearSolver(mem, LS, nullptr), "CVodeSetLinearSolver");
  sundials::check(CVodeSetPreconditioner(mem, &Impl::March::psetup, &Impl::March::psolve),
                  "CVodeSetPreconditioner");
  sundials::check(CVodeSetMaxNumSteps(mem, max_steps), "CVodeSetMaxNumSteps");
  sundials::check(CVodeSetMaxErrTestFails(mem, 20), "CVodeSetMaxErrTestFails");
  sundials::check(CVodeSetMaxConvFails(mem, 50), "CVodeSetMaxConvFails");
  sundials::check(CVodeSetInitStep(mem, 1e-6 / m.disc->rate()), "CVodeSetInitStep");

  PseudoTime2DResult res;
  sundials::Vector rate(N_VClone(y));
  double t = 0, tout = 1e-2, previous_rate = std::numeric_limits<double>::infinity();
  while (true) {
    const int flag = CVode(mem, tout, y, &t, CV_NORMAL);
    if (mr.error) std::rethrow_exception(mr.error);
    long nst = 0;
    CVodeGetNumSteps(mem, &nst);
    res.steps = nst, res.t = t;
    Impl::March::rhs(t, y, rate, &mr);
    res.rate_norm = N_VMaxNorm(rate);
    if (m.options.verbose) {
      int rank = 0;
      MPI_Comm_rank(m.comm, &rank);
      if (rank == 0)
        trace("  pseudo-time t = {:.3e}  steps = {}  max|ds/dt| = {:.3e}", t, nst, res.rate_norm);
    }
    if (flag < 0) {
      res.message = fmt::format("CVODE stopped at t = {:.3e} with flag {} ({})", t, flag,
                                sundials::cvode_flag_name(flag));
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
      res.message = fmt::format(
          "steady to the integrator's accuracy (max|ds/dt| = {:.1e}) at t = {:.3e} after {} steps",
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
  const double* yv = N_VGetArrayPointer(y);
  int finite = 1;
  for (PetscInt i = 0; i < n_local; ++i) finite = finite && std::isfinite(yv[i]);
  MPI_Allreduce(MPI_IN_PLACE, &finite, 1, MPI_INT, MPI_MIN, m.comm);
  if (finite) {
    PetscScalar* a;
    NLRHEO_PETSC(VecGetArray(x, &a));
    std::copy(yv, yv + n_local, a);
    NLRHEO_PETSC(VecRestoreArray(x, &a));
    m.gather(x, s);
  }
  return res;
}

}  // namespace nlrheo
