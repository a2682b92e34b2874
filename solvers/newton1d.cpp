#include "nlrheo/solvers/newton1d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <exception>

#include <petscdmda.h>
#include <petscsnes.h>

#include "petsc_support.hpp"

namespace nlrheo {

struct Newton1D::Impl {
  const Discretization1D* disc;
  NewtonOptions options;
  DM da = nullptr;
  SNES snes = nullptr;
  Mat J = nullptr;
  Tridiagonal tri;
  std::vector<double> thomas_c;  // Thomas scratch
  bool serial = true;
  Vec x = nullptr;               // the iterate, kept between solves
  std::vector<PetscReal> history;
  int residual_evaluations = 0;
  double last_inf_norm = 0;
  std::exception_ptr error;  // exceptions never cross the C callbacks

  Impl(const Discretization1D& d, NewtonOptions o) : disc(&d), options(o), tri(d.size()), thomas_c(d.size()) {}

  static PetscErrorCode residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    try {
      auto* s = static_cast<const double*>(s_);
      auto* R = static_cast<double*>(R_);
      const auto first = static_cast<std::size_t>(info->xs), last = first + static_cast<std::size_t>(info->xm);
      self->disc->residual(s, R, first, last);
      ++self->residual_evaluations;
      for (std::size_t i = first; i < last; ++i) {
        if (!std::isfinite(R[i])) {
          // A trial step overflowed exp(): tell the line search to back off.
          SNES snes = self->snes;
          SNESSetFunctionDomainError(snes);
          break;
        }
      }
    } catch (...) {
      self->error = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  static PetscErrorCode jacobian(DMDALocalInfo* info, void* s_, Mat, Mat P, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    try {
      auto* s = static_cast<const double*>(s_);
      const auto first = static_cast<std::size_t>(info->xs), last = first + static_cast<std::size_t>(info->xm);
      self->disc->jacobian(s, self->tri, first, last);
      const PetscInt n = info->mx;
      if (self->serial) {
        // One rank: the AIJ rows of the 1D star stencil are (i-1, i, i+1), sorted, so the values
        // array is written in place (measured: MatSetValuesStencil per row cost 6x the Jacobian).
        PetscScalar* v;
        NLRHEO_PETSC(MatSeqAIJGetArray(P, &v));
        std::size_t k = 0;
        for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
          if (i > 0) v[k++] = self->tri.lower[i];
          v[k++] = self->tri.diag[i];
          if (i + 1 < static_cast<std::size_t>(n)) v[k++] = self->tri.upper[i];
        }
        NLRHEO_PETSC(MatSeqAIJRestoreArray(P, &v));
      } else {
        for (std::size_t i = first; i < last; ++i) {
          MatStencil row{}, cols[3]{};
          PetscScalar vals[3];
          PetscInt k = 0;
          row.i = static_cast<PetscInt>(i);
          if (row.i > 0) cols[k].i = row.i - 1, vals[k++] = self->tri.lower[i];
          cols[k].i = row.i, vals[k++] = self->tri.diag[i];
          if (row.i + 1 < n) cols[k].i = row.i + 1, vals[k++] = self->tri.upper[i];
          NLRHEO_PETSC(MatSetValuesStencil(P, 1, &row, k, cols, vals, INSERT_VALUES));
        }
      }
      NLRHEO_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
      NLRHEO_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
    } catch (...) {
      self->error = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  // The linear solve on one rank: the Thomas algorithm on the tridiagonal Jacobian the callback
  // just computed (O(n), no symbolic factorisation; like PETSc's LU it does not pivot). Any
  // -pc_type given in PETSC_OPTIONS replaces it.
  static PetscErrorCode thomas(PC pc, Vec b, Vec x) {
    void* ctx;
    PetscCall(PCShellGetContext(pc, &ctx));
    auto* self = static_cast<Impl*>(ctx);
    const PetscScalar* bb;
    PetscScalar* xx;
    PetscCall(VecGetArrayRead(b, &bb));
    PetscCall(VecGetArray(x, &xx));
    const auto& T = self->tri;
    const std::size_t n = T.size();
    auto& c = self->thomas_c;
    double d = T.diag[0];
    bool ok = d != 0;
    c[0] = T.upper[0] / d;
    xx[0] = bb[0] / d;
    for (std::size_t i = 1; i < n && ok; ++i) {
      d = T.diag[i] - T.lower[i] * c[i - 1];
      ok = d != 0 && std::isfinite(d);
      c[i] = T.upper[i] / d;
      xx[i] = (bb[i] - T.lower[i] * xx[i - 1]) / d;
    }
    for (std::size_t i = n - 1; ok && i-- > 0;) xx[i] -= c[i] * xx[i + 1];
    PetscCall(VecRestoreArray(x, &xx));
    PetscCall(VecRestoreArrayRead(b, &bb));
    if (!ok) PetscCall(PCSetFailedReason(pc, PC_FACTOR_NUMERIC_ZEROPIVOT));
    return PETSC_SUCCESS;
  }

  // petsc::classify_convergence decides (shared with the 2D solver).
  static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal, PetscReal step_norm, PetscReal fnorm,
                                  SNESConvergedReason* reason, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    PetscReal inf = 0, s_inf = 0;
    PetscCall(petsc::max_norms(snes, &inf, &s_inf));
    self->last_inf_norm = inf;
    if (self->options.verbose) std::fprintf(stderr, "  newton %3d  |R|_inf = %.3e  |R|_2 = %.3e\n", (int)it, inf, fnorm);
    *reason = petsc::classify_convergence({static_cast<int>(it), inf, fnorm, step_norm, s_inf,
                                           static_cast<double>(self->disc->size()), self->options.tolerance,
                                           self->disc->residual_scale(), self->options.max_iterations});
    return PETSC_SUCCESS;
  }
};

Newton1D::Newton1D(const Discretization1D& disc, NewtonOptions options)
    : impl_(std::make_unique<Impl>(disc, options)) {
  petsc::ensure_initialized();
  auto& m = *impl_;
  const auto n = static_cast<PetscInt>(disc.size());
  if (static_cast<std::size_t>(n) != disc.size() || n < 3)
    throw InputError(fmt::format("grid.n = {}: must be in [3, 2^31) for PETSc's 32-bit indices", disc.size()));
  NLRHEO_PETSC(DMDACreate1d(PETSC_COMM_WORLD, DM_BOUNDARY_NONE, n, 1, 1, nullptr, &m.da));
  NLRHEO_PETSC(DMSetUp(m.da));
  NLRHEO_PETSC(SNESCreate(PETSC_COMM_WORLD, &m.snes));
  NLRHEO_PETSC(SNESSetDM(m.snes, m.da));
  NLRHEO_PETSC(SNESSetType(m.snes, SNESNEWTONLS));
  NLRHEO_PETSC(DMDASNESSetFunctionLocal(m.da, INSERT_VALUES, &Impl::residual, &m));
  NLRHEO_PETSC(DMCreateMatrix(m.da, &m.J));
  NLRHEO_PETSC(SNESSetJacobian(m.snes, m.J, m.J, nullptr, nullptr));
  NLRHEO_PETSC(DMDASNESSetJacobianLocal(m.da, &Impl::jacobian, &m));
  NLRHEO_PETSC(SNESSetConvergenceTest(m.snes, &Impl::converged, &m, nullptr));
  NLRHEO_PETSC(SNESSetTolerances(m.snes, 0, 0, 0, options.max_iterations + 1, 100000));

  SNESLineSearch ls;
  NLRHEO_PETSC(SNESGetLineSearch(m.snes, &ls));
  NLRHEO_PETSC(SNESLineSearchSetType(ls, SNESLINESEARCHBT));

  KSP ksp;
  PC pc;
  NLRHEO_PETSC(SNESGetKSP(m.snes, &ksp));
  NLRHEO_PETSC(KSPSetType(ksp, KSPPREONLY));
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  PetscMPIInt size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  m.serial = size == 1;
  if (m.serial) {
    NLRHEO_PETSC(PCSetType(pc, PCSHELL));
    NLRHEO_PETSC(PCShellSetContext(pc, &m));
    NLRHEO_PETSC(PCShellSetApply(pc, &Impl::thomas));
    NLRHEO_PETSC(PCShellSetName(pc, "nlrheo tridiagonal (Thomas)"));
  } else {
    NLRHEO_PETSC(PCSetType(pc, PCREDUNDANT));
  }
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, &m.x));
  m.history.assign(static_cast<std::size_t>(options.max_iterations) + 2, 0.0);
  NLRHEO_PETSC(SNESSetConvergenceHistory(m.snes, m.history.data(), nullptr,
                                         static_cast<PetscInt>(m.history.size()), PETSC_TRUE));
  NLRHEO_PETSC(SNESSetFromOptions(m.snes));  // PETSC_OPTIONS may override (e.g. -snes_test_jacobian)
}

Newton1D::~Newton1D() {
  if (!impl_) return;
  if (impl_->x) VecDestroy(&impl_->x);
  if (impl_->J) MatDestroy(&impl_->J);
  if (impl_->snes) SNESDestroy(&impl_->snes);
  if (impl_->da) DMDestroy(&impl_->da);
}

void Newton1D::set_discretization(const Discretization1D& disc) {
  if (disc.size() != impl_->tri.size()) throw NumericalError("Newton1D: discretisation size changed");
  impl_->disc = &disc;
}

NewtonResult Newton1D::solve(std::span<double> s) {
  auto& m = *impl_;
  m.residual_evaluations = 0;
  m.error = nullptr;
  Vec x = m.x;
  PetscInt lo = 0, hi = 0;
  NLRHEO_PETSC(VecGetOwnershipRange(x, &lo, &hi));
  PetscScalar* xa;
  NLRHEO_PETSC(VecGetArray(x, &xa));
  for (PetscInt i = lo; i < hi; ++i) xa[i - lo] = s[static_cast<std::size_t>(i)];
  NLRHEO_PETSC(VecRestoreArray(x, &xa));

  const PetscErrorCode ierr = SNESSolve(m.snes, nullptr, x);
  if (m.error) std::rethrow_exception(m.error);
  NLRHEO_PETSC(ierr);

  NewtonResult r;
  SNESConvergedReason reason;
  PetscInt its = 0, nhist = 0;
  NLRHEO_PETSC(SNESGetConvergedReason(m.snes, &reason));
  NLRHEO_PETSC(SNESGetIterationNumber(m.snes, &its));
  PetscReal* hist = nullptr;
  NLRHEO_PETSC(SNESGetConvergenceHistory(m.snes, &hist, nullptr, &nhist));
  r.converged = reason > 0;
  r.reason = SNESConvergedReasons[reason];
  r.iterations = static_cast<int>(its);
  r.residual_evaluations = m.residual_evaluations;
  r.residual_norm = m.last_inf_norm;
  r.history.assign(hist, hist + nhist);

  if (m.serial) {
    const PetscScalar* aa;
    NLRHEO_PETSC(VecGetArrayRead(x, &aa));
    std::copy(aa, aa + s.size(), s.begin());
    NLRHEO_PETSC(VecRestoreArrayRead(x, &aa));
  } else {
    // Gather the solution (all of it on every rank: the 1D problem is small).
    VecScatter scatter;
    Vec all;
    NLRHEO_PETSC(VecScatterCreateToAll(x, &scatter, &all));
    NLRHEO_PETSC(VecScatterBegin(scatter, x, all, INSERT_VALUES, SCATTER_FORWARD));
    NLRHEO_PETSC(VecScatterEnd(scatter, x, all, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* aa;
    NLRHEO_PETSC(VecGetArrayRead(all, &aa));
    for (std::size_t i = 0; i < s.size(); ++i) s[i] = aa[i];
    NLRHEO_PETSC(VecRestoreArrayRead(all, &aa));
    VecScatterDestroy(&scatter);
    VecDestroy(&all);
  }
  return r;
}

}  // namespace nlrheo
