// The PETSc path of Newton1D (newton1d.hpp): SNES newtonls with the bt line search on a 1D DMDA,
// the Thomas algorithm as a PCSHELL on one rank, PCREDUNDANT on several. Part of the PETSc
// module (petsc_module.hpp); the residual, the Jacobian, the Thomas solve and the convergence
// rule are the caller's (Newton1DHost), so both paths evaluate the same code.
#include <algorithm>
#include <cmath>
#include <exception>
#include <memory>
#include <vector>

#include <petscdmda.h>
#include <petscsnes.h>

#include "petsc_entry.hpp"
#include "petsc_handles.hpp"
#include "petsc_support.hpp"

namespace nlrheo::petsc {

namespace {

class SnesNewton1D final : public petsc_module::Newton1DSnes {
 public:
  SnesNewton1D(petsc_module::Newton1DHost& host, bool one_rank) : host_(host), one_rank_(one_rank) {
    create();
  }
  NewtonResult solve(std::span<double> s) override;

 private:
  petsc_module::Newton1DHost& host_;
  bool one_rank_;
  // (owned: destroyed in reverse order, x first, da last, also when set-up throws)
  Handle<DM> da_;
  Handle<SNES> snes_;
  Handle<Mat> J_;
  Handle<Vec> x_;  // the iterate, kept between solves
  std::vector<PetscReal> history_;
  std::exception_ptr error_;  // exceptions never cross the C callbacks

  void create();

  static PetscErrorCode residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx) {
    auto* self = static_cast<SnesNewton1D*>(ctx);
    try {
      auto* s = static_cast<const double*>(s_);
      auto* R = static_cast<double*>(R_);
      const auto first = static_cast<std::size_t>(info->xs),
                 last = first + static_cast<std::size_t>(info->xm);
      self->host_.residual(s, R, first, last);
      for (std::size_t i = first; i < last; ++i) {
        if (!std::isfinite(R[i])) {
          // A trial step overflowed exp(): tell the line search to back off.
          SNES snes = self->snes_;
          SNESSetFunctionDomainError(snes);
          break;
        }
      }
    } catch (...) {
      self->error_ = std::current_exception();
      return PETSC_ERR_LIB;
    }
    return PETSC_SUCCESS;
  }

  static PetscErrorCode jacobian(DMDALocalInfo* info, void* s_, Mat, Mat P, void* ctx) {
    auto* self = static_cast<SnesNewton1D*>(ctx);
    try {
      auto* s = static_cast<const double*>(s_);
      const auto first = static_cast<std::size_t>(info->xs),
                 last = first + static_cast<std::size_t>(info->xm);
      self->host_.jacobian(s, first, last);
      const Tridiagonal& tri = self->host_.tridiagonal();
      const PetscInt n = info->mx;
      if (self->one_rank_) {
        // One rank: the AIJ rows of the 1D star stencil are (i-1, i, i+1), sorted, so the values
        // array is written in place (measured: MatSetValuesStencil per row cost 6x the Jacobian).
        PetscScalar* v;
        NLRHEO_PETSC(MatSeqAIJGetArray(P, &v));
        std::size_t k = 0;
        for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
          if (i > 0) v[k++] = tri.lower[i];
          v[k++] = tri.diag[i];
          if (i + 1 < static_cast<std::size_t>(n)) v[k++] = tri.upper[i];
        }
        NLRHEO_PETSC(MatSeqAIJRestoreArray(P, &v));
      } else {
        for (std::size_t i = first; i < last; ++i) {
          MatStencil row{}, cols[3]{};
          PetscScalar vals[3];
          PetscInt k = 0;
          row.i = static_cast<PetscInt>(i);
          if (row.i > 0) cols[k].i = row.i - 1, vals[k++] = tri.lower[i];
          cols[k].i = row.i, vals[k++] = tri.diag[i];
          if (row.i + 1 < n) cols[k].i = row.i + 1, vals[k++] = tri.upper[i];
          NLRHEO_PETSC(MatSetValuesStencil(P, 1, &row, k, cols, vals, INSERT_VALUES));
        }
      }
      NLRHEO_PETSC(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
      NLRHEO_PETSC(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
    } catch (...) {
      self->error_ = std::current_exception();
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
    auto* self = static_cast<SnesNewton1D*>(ctx);
    const PetscScalar* bb;
    PetscScalar* xx;
    PetscCall(VecGetArrayRead(b, &bb));
    PetscCall(VecGetArray(x, &xx));
    const bool ok = self->host_.solve_tridiagonal(bb, xx);
    PetscCall(VecRestoreArray(x, &xx));
    PetscCall(VecRestoreArrayRead(b, &bb));
    if (!ok) PetscCall(PCSetFailedReason(pc, PC_FACTOR_NUMERIC_ZEROPIVOT));
    return PETSC_SUCCESS;
  }

  // The caller's rule decides (classify_convergence, shared with the serial path and 2D).
  static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal, PetscReal step_norm, PetscReal fnorm,
                                  SNESConvergedReason* reason, void* ctx) {
    auto* self = static_cast<SnesNewton1D*>(ctx);
    PetscReal inf = 0, s_inf = 0;
    PetscCall(max_norms(snes, &inf, &s_inf));
    *reason = static_cast<SNESConvergedReason>(
        self->host_.classify(static_cast<int>(it), inf, fnorm, step_norm, s_inf));
    return PETSC_SUCCESS;
  }
};

void SnesNewton1D::create() {
  ensure_initialized();
  const auto n = static_cast<PetscInt>(host_.size());
  NLRHEO_PETSC(DMDACreate1d(PETSC_COMM_WORLD, DM_BOUNDARY_NONE, n, 1, 1, nullptr, da_.out()));
  NLRHEO_PETSC(DMSetUp(da_));
  create_dmda_newton(PETSC_COMM_WORLD, da_, {&residual, &jacobian, &converged, this},
                     host_.max_iterations() + 1, petsc_module::kNewton1DMaxResiduals, snes_.out(), J_.out());

  KSP ksp;
  PC pc;
  NLRHEO_PETSC(SNESGetKSP(snes_, &ksp));
  NLRHEO_PETSC(KSPSetType(ksp, KSPPREONLY));
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  if (one_rank_) {
    NLRHEO_PETSC(PCSetType(pc, PCSHELL));
    NLRHEO_PETSC(PCShellSetContext(pc, this));
    NLRHEO_PETSC(PCShellSetApply(pc, &thomas));
    NLRHEO_PETSC(PCShellSetName(pc, "nlrheo tridiagonal (Thomas)"));
  } else {
    NLRHEO_PETSC(PCSetType(pc, PCREDUNDANT));
  }
  NLRHEO_PETSC(DMCreateGlobalVector(da_, x_.out()));
  history_.assign(static_cast<std::size_t>(host_.max_iterations()) + 2, 0.0);
  NLRHEO_PETSC(SNESSetConvergenceHistory(snes_, history_.data(), nullptr,
                                         static_cast<PetscInt>(history_.size()), PETSC_TRUE));
  NLRHEO_PETSC(SNESSetFromOptions(snes_));  // PETSC_OPTIONS may override (e.g. -snes_test_jacobian)
}

NewtonResult SnesNewton1D::solve(std::span<double> s) {
  error_ = nullptr;
  Vec x = x_;
  PetscInt lo = 0, hi = 0;
  NLRHEO_PETSC(VecGetOwnershipRange(x, &lo, &hi));
  PetscScalar* xa;
  NLRHEO_PETSC(VecGetArray(x, &xa));
  for (PetscInt i = lo; i < hi; ++i) xa[i - lo] = s[static_cast<std::size_t>(i)];
  NLRHEO_PETSC(VecRestoreArray(x, &xa));

  const SnesOutcome o = solve_snes(snes_, x, error_);
  NewtonResult r;
  PetscInt nhist = 0;
  PetscReal* hist = nullptr;
  NLRHEO_PETSC(SNESGetConvergenceHistory(snes_, &hist, nullptr, &nhist));
  r.converged = o.reason > 0;
  r.reason = SNESConvergedReasons[o.reason];
  r.iterations = static_cast<int>(o.iterations);
  r.residual_evaluations = host_.residual_evaluations();
  r.residual_norm = host_.last_inf_norm();
  r.history.assign(hist, hist + nhist);

  if (one_rank_) {
    const PetscScalar* aa;
    NLRHEO_PETSC(VecGetArrayRead(x, &aa));
    std::copy(aa, aa + s.size(), s.begin());
    NLRHEO_PETSC(VecRestoreArrayRead(x, &aa));
  } else {
    // Gather the solution (all of it on every rank: the 1D problem is small).
    Handle<VecScatter> scatter;
    Handle<Vec> all;
    NLRHEO_PETSC(VecScatterCreateToAll(x, scatter.out(), all.out()));
    NLRHEO_PETSC(VecScatterBegin(scatter, x, all, INSERT_VALUES, SCATTER_FORWARD));
    NLRHEO_PETSC(VecScatterEnd(scatter, x, all, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* aa;
    NLRHEO_PETSC(VecGetArrayRead(all, &aa));
    for (std::size_t i = 0; i < s.size(); ++i) s[i] = aa[i];
    NLRHEO_PETSC(VecRestoreArrayRead(all, &aa));
  }
  return r;
}

}  // namespace

std::unique_ptr<petsc_module::Newton1DSnes> make_newton1d_snes(petsc_module::Newton1DHost& host,
                                                               bool one_rank) {
  return std::make_unique<SnesNewton1D>(host, one_rank);
}

}  // namespace nlrheo::petsc
