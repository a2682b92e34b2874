#pragma once
// The state of one Newton2D, shared by its three parts: the SNES set-up and solve
// (newton2d.cpp), the CVODE pseudo-time march (newton2d_march.cpp) and the gradient
// integration (newton2d_gradient.cpp). Private to the solvers layer.
#include <exception>
#include <memory>
#include <vector>

#include <petscdmda.h>
#include <petscsnes.h>

#include "nlrheo/solvers/newton2d.hpp"
#include "petsc_handles.hpp"
#include "petsc_support.hpp"

namespace nlrheo {

/// Levels of geometric multigrid a DMDA direction allows: each coarsening halves the number
/// of intervals (n - 1, or n when periodic), which must stay even and >= 4 (solve2d_common.cpp).
int mg_levels(int n, bool periodic);

/// Configures the preconditioner of `ksp` for the 2D Jacobian (the choice resolved by
/// resolve_preconditioner). `with_dm`: the KSP carries the DMDA, so geometric MG is possible.
void configure_pc(KSP ksp, const StressField2D& f, Preconditioner choice, bool with_dm, MPI_Comm comm);

struct Newton2D::Impl {
  const Discretization2D* disc;  // the bound one (rebind: a sweep's next value on the same grid)
  Solver2DOptions options;
  MPI_Comm comm;
  bool on_world;
  // The grid the DMDA was made for: rebind and fits compare against these.
  int n_x, n_z;
  bool periodic_x, periodic_z;
  double L_x, L_z;
  // Declared in creation order, so they are destroyed in reverse: J, snes, then the DMDA.
  petsc::Handle<DM> da;
  petsc::Handle<SNES> snes;
  petsc::Handle<Mat> J;
  petsc::NaturalGather gathered;  // gather's objects, destroyed before the DMDA
  // integrate_gradient's Poisson operator, its null space (the constants) and CG + GAMG on it,
  // made at its first call (newton2d_gradient.cpp); destroyed KSP first.
  petsc::Handle<Mat> poisson;
  petsc::Handle<MatNullSpace> poisson_constants;
  petsc::Handle<KSP> poisson_ksp;
  // Rediscretised multigrid levels (solver.coarse_operators): each coarse DMDA's field (the fine
  // one sampled at its nodes) and the law on it, made at the level's first Jacobian after a bind.
  std::vector<std::unique_ptr<StressField2D>> level_fields;
  std::vector<std::unique_ptr<Discretization2D>> level_discs;
  /// The discretisation on the grid of `info` (the bound one on the fine grid).
  const Discretization2D& disc_on(const DMDALocalInfo* info);
  std::vector<double> history;
  // The certifying step (docs/numerics.md#certifying-step): set by update() when the iterate
  // already meets the tolerance and only the last step's size is left to check.
  bool certifying = false;
  int certifying_steps = 0;
  int residual_evaluations = 0;
  double last_inf_norm = 0;
  std::exception_ptr error;  // exceptions never cross the C callbacks

  Impl(const Discretization2D& d, const Solver2DOptions& o, bool world)
      : disc(&d),
        options(o),
        comm(world ? PETSC_COMM_WORLD : PETSC_COMM_SELF),
        on_world(world),
        n_x(d.field().n_x),
        n_z(d.field().n_z),
        periodic_x(d.field().periodic_x),
        periodic_z(d.field().periodic_z),
        L_x(d.field().L_x),
        L_z(d.field().L_z) {}
  /// True when `f` has the grid of the DMDA (nodes, periodicity and lengths).
  bool same_grid(const StressField2D& f) const {
    return f.n_x == n_x && f.n_z == n_z && f.periodic_x == periodic_x && f.periodic_z == periodic_z &&
           f.L_x == L_x && f.L_z == L_z;
  }

  static Patch2D patch_of(const DMDALocalInfo* info) {
    return Patch2D{info->xs, info->xm, info->ys, info->ym, info->gxs, info->gxm, info->gys, info->gym};
  }

  /// R on the owned patch from a ghosted array (PETSc's [j][i] arrays are contiguous).
  void eval_residual(const DMDALocalInfo* info, PetscScalar** s, PetscScalar** R) const {
    disc->residual(&s[info->gys][info->gxs], patch_of(info), &R[info->ys][info->xs]);
  }
  /// The Jacobian dR/ds at the ghosted patch `s` into `P` (assembled).
  void assemble(const DMDALocalInfo* info, PetscScalar** s, Mat P);

  /// The full-grid `s` (natural order) into the distributed vector `x` (this rank's part).
  void to_global(const std::vector<double>& s, Vec x) const;
  /// The full grid on every rank, in natural order j * n_x + i.
  void gather(Vec x, std::vector<double>& s);

  // SNES callbacks (newton2d.cpp).
  static PetscErrorCode residual(DMDALocalInfo* info, void* s_, void* R_, void* ctx);
  static PetscErrorCode jacobian(DMDALocalInfo* info, void* s_, Mat, Mat P, void* ctx);
  static PetscErrorCode update(SNES snes, PetscInt step);
  /// Switches the certifying step on or off (SNES's Jacobian lag -1 or 1).
  PetscErrorCode set_certifying(bool on);
  static PetscErrorCode converged(SNES snes, PetscInt it, PetscReal, PetscReal step_norm, PetscReal fnorm,
                                  SNESConvergedReason* reason, void* ctx);

  /// The state of one pseudo-time march and CVODE's callbacks (newton2d_march.cpp).
  struct March;
};

}  // namespace nlrheo
