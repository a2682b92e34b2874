#include "nlrheo/solvers/newton1d.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>

#include <petscdmda.h>
#include <petscsnes.h>

#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"
#include "petsc_handles.hpp"
#include "petsc_support.hpp"

namespace nlrheo {

namespace {
// Sum of squares and max |.| in one pass (the sum in index order). A non-finite entry makes
// the sum non-finite.
struct Norms {
  double sq = 0, inf = 0;
};
Norms norms(const std::vector<double>& v) {
  Norms r;
  for (double x : v) r.sq += x * x, r.inf = std::max(r.inf, std::fabs(x));
  return r;
}
}  // namespace

struct Newton1D::Impl {
  const Discretization1D* disc;
  NewtonOptions options;
  bool use_serial = false;  // the serial path first (see choose_backend)
  bool one_rank = true;
  // PETSc path (created on first use)
  // (owned: destroyed in reverse order, x first, da last, also when set-up throws)
  petsc::Handle<DM> da;
  petsc::Handle<SNES> snes;
  petsc::Handle<Mat> J;
  petsc::Handle<Vec> x;  // the iterate, kept between solves
  std::vector<PetscReal> history;
  Tridiagonal tri;
  std::vector<double> thomas_c;  // Thomas scratch
  // serial path: iterate, residual, step, trial point, its residual
  std::vector<double> sx, sR, sy, sw, sG;
  int residual_evaluations = 0;
  double last_inf_norm = 0;
  Newton1D::SolveControl control;  // of the current solve
  std::exception_ptr error;        // exceptions never cross the C callbacks

  Impl(const Discretization1D& d, NewtonOptions o)
      : disc(&d), options(o), tri(d.size()), thomas_c(d.size()) {}

  // The one place that picks the path. The serial path needs the whole grid on this rank; the
  // PETSc path is kept whenever the user talks to PETSc (PETSC_OPTIONS), so that its options
  // (monitors, -snes_test_jacobian, another -pc_type, -log_view) act as documented.
  static bool choose_backend(NewtonBackend b, bool one_rank) {
    if (!one_rank || b == NewtonBackend::Petsc) return false;
    if (b == NewtonBackend::Serial) return true;
    const char* env = std::getenv("PETSC_OPTIONS");
    return env == nullptr || *env == '\0';
  }

  // The convergence rule, shared by both paths (petsc::classify_convergence decides).
  SNESConvergedReason classify(int it, double inf, double fnorm, double step_norm, double s_inf) {
    last_inf_norm = inf;
    if (options.verbose)
      trace("  newton {:3d}  |R|_inf = {:.3e}  |R|_2 = {:.3e}  |step|_2 = {:.3e}", it, inf, fnorm, step_norm);
    const SNESConvergedReason reason =
        petsc::classify_convergence({it, inf, fnorm, step_norm, s_inf, static_cast<double>(disc->size()),
                                     options.tolerance, disc->residual_scale(), options.max_iterations});
    const double early = control.early_stop_step;
    if (reason == SNES_CONVERGED_ITERATING && it > 0 && early > 0 && step_norm <= early &&
        inf <= early * early * disc->residual_scale())
      return SNES_CONVERGED_FNORM_ABS;
    return reason;
  }

  void create_petsc();
  NewtonResult solve_petsc(std::span<double> s);
  bool solve_serial(std::span<double> s, NewtonResult& r);

  static PetscErrorCode residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx) {
    auto* self = static_cast<Impl*>(ctx);
    try {
      auto* s = static_cast<const double*>(s_);
      auto* R = static_cast<double*>(R_);
      const auto first = static_cast<std::size_t>(info->xs),
                 last = first + static_cast<std::size_t>(info->xm);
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
      const auto first = static_cast<std::size_t>(info->xs),
                 last = first + static_cast<std::size_t>(info->xm);
      self->disc->jacobian(s, self->tri, first, last);
      const PetscInt n = info->mx;
      if (self->one_rank) {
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
    const bool ok = solve_tridiagonal(self->tri, bb, xx, self->thomas_c.data());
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
    *reason = self->classify(static_cast<int>(it), inf, fnorm, step_norm, s_inf);
    return PETSC_SUCCESS;
  }
};

Newton1D::Newton1D(const Discretization1D& disc, NewtonOptions options)
    : impl_(std::make_unique<Impl>(disc, options)) {
  // A lone process on the serial path never needs PETSc: initialised only for the PETSc path.
  const bool alone = petsc::alone_and_uninitialized();
  if (!alone) petsc::ensure_initialized();
  auto& m = *impl_;
  const auto n = static_cast<PetscInt>(disc.size());
  if (static_cast<std::size_t>(n) != disc.size() || n < 3)
    throw InputError(
        fmt::format("grid.n = {}: must be in [3, 2^31) for PETSc's 32-bit indices", disc.size()));
  PetscMPIInt size = 1;
  if (!alone) MPI_Comm_size(PETSC_COMM_WORLD, &size);
  m.one_rank = size == 1;
  m.use_serial = Impl::choose_backend(options.backend, m.one_rank);
  if (!m.use_serial) m.create_petsc();
}

void Newton1D::Impl::create_petsc() {
  petsc::ensure_initialized();
  auto& m = *this;
  const auto n = static_cast<PetscInt>(disc->size());
  NLRHEO_PETSC(DMDACreate1d(PETSC_COMM_WORLD, DM_BOUNDARY_NONE, n, 1, 1, nullptr, m.da.out()));
  NLRHEO_PETSC(DMSetUp(m.da));
  petsc::create_dmda_newton(PETSC_COMM_WORLD, m.da, {&Impl::residual, &Impl::jacobian, &Impl::converged, &m},
                            options.max_iterations + 1, 100000, m.snes.out(), m.J.out());

  KSP ksp;
  PC pc;
  NLRHEO_PETSC(SNESGetKSP(m.snes, &ksp));
  NLRHEO_PETSC(KSPSetType(ksp, KSPPREONLY));
  NLRHEO_PETSC(KSPGetPC(ksp, &pc));
  if (m.one_rank) {
    NLRHEO_PETSC(PCSetType(pc, PCSHELL));
    NLRHEO_PETSC(PCShellSetContext(pc, &m));
    NLRHEO_PETSC(PCShellSetApply(pc, &Impl::thomas));
    NLRHEO_PETSC(PCShellSetName(pc, "nlrheo tridiagonal (Thomas)"));
  } else {
    NLRHEO_PETSC(PCSetType(pc, PCREDUNDANT));
  }
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, m.x.out()));
  m.history.assign(static_cast<std::size_t>(options.max_iterations) + 2, 0.0);
  NLRHEO_PETSC(SNESSetConvergenceHistory(m.snes, m.history.data(), nullptr,
                                         static_cast<PetscInt>(m.history.size()), PETSC_TRUE));
  NLRHEO_PETSC(SNESSetFromOptions(m.snes));  // PETSC_OPTIONS may override (e.g. -snes_test_jacobian)
}

Newton1D::~Newton1D() = default;

void Newton1D::set_discretization(const Discretization1D& disc) {
  if (disc.size() != impl_->tri.size()) throw NumericalError("Newton1D: discretisation size changed");
  impl_->disc = &disc;
}

NewtonResult Newton1D::solve(std::span<double> s) { return solve(s, SolveControl{}); }

NewtonResult Newton1D::solve(std::span<double> s, SolveControl control) {
  auto& m = *impl_;
  m.control = control;
  if (s.size() != m.disc->size()) throw NumericalError("Newton1D: initial guess size differs from the grid");
  m.error = nullptr;
  NewtonResult r;
  if (m.use_serial) {
    if (m.solve_serial(s, r)) return r;
    // Not a plain full-step Newton convergence: SNES redoes the solve from the same guess.
    if (!m.snes) m.create_petsc();
    r = m.solve_petsc(s);
    r.backend = "serial->petsc";
    return r;
  }
  r = m.solve_petsc(s);
  r.backend = "petsc";
  return r;
}

// newtonls with full steps, as PETSc runs it: R(x0), test at iteration 0; then per iteration
// J(x), y = J^-1 R, the bt line search's full-step test on w = x - y, x = w, test. Returns
// false (and leaves `s` alone) whenever SNES would do anything else, or the iteration does not
// converge; the caller then hands the solve to SNES.
bool Newton1D::Impl::solve_serial(std::span<double> s, NewtonResult& r) {
  const std::size_t n = disc->size();
  sx.assign(s.begin(), s.end());
  sR.resize(n), sy.resize(n), sw.resize(n), sG.resize(n);
  residual_evaluations = 0;
  r.history.clear();
  disc->residual(sx.data(), sR.data(), 0, n);
  ++residual_evaluations;
  const Norms r0 = norms(sR);
  if (!std::isfinite(r0.sq)) return false;  // SNES: domain error at the guess (or an overflowing norm)
  double fnorm = std::sqrt(r0.sq);
  r.history.push_back(fnorm);
  SNESConvergedReason reason = classify(0, r0.inf, fnorm, 0, norms(sx).inf);
  int it = 0;
  constexpr double kAlpha = 1e-4;   // bt's sufficient-decrease parameter (PETSc's default)
  constexpr double kMaxStep = 1e8;  // bt's maxstep (PETSc's default): larger steps get scaled
  while (reason == SNES_CONVERGED_ITERATING) {
    disc->jacobian(sx.data(), tri, 0, n);
    if (!solve_tridiagonal(tri, sR.data(), sy.data(), thomas_c.data())) return false;
    // One pass: |y|, the bt line search's initial slope (F, J y), the trial point w = x - y, |w|.
    double ysq = 0, slope = 0, w_inf = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double y = sy[i];
      double jy = tri.diag[i] * y;
      if (i > 0) jy = tri.lower[i] * sy[i - 1] + jy;
      if (i + 1 < n) jy += tri.upper[i] * sy[i + 1];
      ysq += y * y;
      slope += sR[i] * jy;
      sw[i] = sx[i] - y;
      w_inf = std::max(w_inf, std::fabs(sw[i]));
    }
    const double ynorm = std::sqrt(ysq);
    if (!(ynorm > 0 && ynorm <= kMaxStep)) return false;
    if (slope > 0) slope = -slope;
    if (slope == 0) slope = -1;
    disc->residual(sw.data(), sG.data(), 0, n);
    ++residual_evaluations;
    const Norms g = norms(sG);
    if (!std::isfinite(g.sq)) return false;
    const double gnorm = std::sqrt(g.sq);
    // bt's test of the full step
    if (!(0.5 * gnorm * gnorm <= 0.5 * fnorm * fnorm + kAlpha * slope)) return false;  // would backtrack
    std::swap(sx, sw);
    std::swap(sR, sG);
    fnorm = gnorm;
    ++it;
    r.history.push_back(fnorm);
    reason = classify(it, g.inf, fnorm, ynorm, w_inf);
  }
  if (reason <= 0) return false;  // diverged or out of iterations: SNES's verdict and diagnostics
  r.converged = true;
  r.reason = SNESConvergedReasons[reason];
  r.iterations = it;
  r.residual_evaluations = residual_evaluations;
  r.residual_norm = last_inf_norm;
  r.backend = "serial";
  std::copy(sx.begin(), sx.end(), s.begin());
  return true;
}

NewtonResult Newton1D::Impl::solve_petsc(std::span<double> s) {
  auto& m = *this;
  m.residual_evaluations = 0;
  m.error = nullptr;
  Vec x = m.x;
  PetscInt lo = 0, hi = 0;
  NLRHEO_PETSC(VecGetOwnershipRange(x, &lo, &hi));
  PetscScalar* xa;
  NLRHEO_PETSC(VecGetArray(x, &xa));
  for (PetscInt i = lo; i < hi; ++i) xa[i - lo] = s[static_cast<std::size_t>(i)];
  NLRHEO_PETSC(VecRestoreArray(x, &xa));

  const petsc::SnesOutcome o = petsc::solve_snes(m.snes, x, m.error);
  NewtonResult r;
  PetscInt nhist = 0;
  PetscReal* hist = nullptr;
  NLRHEO_PETSC(SNESGetConvergenceHistory(m.snes, &hist, nullptr, &nhist));
  r.converged = o.reason > 0;
  r.reason = SNESConvergedReasons[o.reason];
  r.iterations = static_cast<int>(o.iterations);
  r.residual_evaluations = m.residual_evaluations;
  r.residual_norm = m.last_inf_norm;
  r.history.assign(hist, hist + nhist);

  if (m.one_rank) {
    const PetscScalar* aa;
    NLRHEO_PETSC(VecGetArrayRead(x, &aa));
    std::copy(aa, aa + s.size(), s.begin());
    NLRHEO_PETSC(VecRestoreArrayRead(x, &aa));
  } else {
    // Gather the solution (all of it on every rank: the 1D problem is small).
    petsc::Handle<VecScatter> scatter;
    petsc::Handle<Vec> all;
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

}  // namespace nlrheo
