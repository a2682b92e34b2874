#include "support/poisson_yardstick.hpp"

#include <petscdmda.h>
#include <petscksp.h>

#include "nlrheo/solvers/solve2d.hpp"
#include "support/timing.hpp"

namespace nlrheo::bench {

namespace {

struct Spacing {
  double h_x, h_z;  // of the finest grid; coarse DMDAs have the same extent
  int fine_n_x, fine_n_z;
  bool periodic_x, periodic_z;
};

// The 5-point operator on whichever level's DMDA PCMG asks for (spacing scaled to that level).
PetscErrorCode compute_operator(KSP ksp, Mat, Mat P, void* ctx) {
  const auto* sp = static_cast<const Spacing*>(ctx);
  DM da;
  PetscCall(KSPGetDM(ksp, &da));
  DMDALocalInfo info;
  PetscCall(DMDAGetLocalInfo(da, &info));
  const double hx =
      sp->periodic_x ? sp->h_x * sp->fine_n_x / info.mx : sp->h_x * (sp->fine_n_x - 1) / (info.mx - 1);
  const double hz =
      sp->periodic_z ? sp->h_z * sp->fine_n_z / info.my : sp->h_z * (sp->fine_n_z - 1) / (info.my - 1);
  const double ax = 1 / (hx * hx), az = 1 / (hz * hz);
  // Dirichlet nodes keep only their diagonal (of the interior's size) and the interior rows drop
  // their columns: the operator stays symmetric, as CG needs.
  auto fixed = [&](PetscInt i, PetscInt j) {
    return (!sp->periodic_x && (i == 0 || i == info.mx - 1)) ||
           (!sp->periodic_z && (j == 0 || j == info.my - 1));
  };
  for (PetscInt j = info.ys; j < info.ys + info.ym; ++j)
    for (PetscInt i = info.xs; i < info.xs + info.xm; ++i) {
      MatStencil row{}, col[5]{};
      row.i = i, row.j = j;
      PetscScalar v[5] = {2 * (ax + az)};
      col[0] = row;
      int count = 1;
      if (!fixed(i, j)) {
        const PetscInt ni[4] = {i - 1, i + 1, i, i}, nj[4] = {j, j, j - 1, j + 1};
        for (int k = 0; k < 4; ++k) {
          if (fixed(ni[k], nj[k])) continue;
          col[count].i = ni[k], col[count].j = nj[k];
          v[count++] = k < 2 ? -ax : -az;
        }
      }
      PetscCall(MatSetValuesStencil(P, 1, &row, count, col, v, INSERT_VALUES));
    }
  PetscCall(MatAssemblyBegin(P, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(P, MAT_FINAL_ASSEMBLY));
  return 0;
}

PetscErrorCode compute_rhs(KSP ksp, Vec b, void*) {
  PetscCall(VecSet(b, 1.0));
  (void)ksp;
  return 0;
}

}  // namespace

PoissonCost poisson_yardstick(int n_x, int n_z, bool periodic_x, bool periodic_z, double h_x, double h_z,
                              int levels) {
  (void)nlrheo::output_rank();  // initialises PETSc
  Spacing sp{h_x, h_z, n_x, n_z, periodic_x, periodic_z};
  DM da;
  DMDACreate2d(PETSC_COMM_WORLD, periodic_x ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE,
               periodic_z ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_NONE, DMDA_STENCIL_STAR, n_x, n_z,
               PETSC_DECIDE, PETSC_DECIDE, 1, 1, nullptr, nullptr, &da);
  DMSetUp(da);
  const double t0 = cpu_seconds();
  const Clock::time_point w0 = Clock::now();
  KSP ksp;
  KSPCreate(PETSC_COMM_WORLD, &ksp);
  KSPSetOptionsPrefix(ksp, "poisson_");  // options of its own (-poisson_ksp_monitor)
  KSPSetDM(ksp, da);
  KSPSetComputeOperators(ksp, compute_operator, &sp);
  KSPSetComputeRHS(ksp, compute_rhs, nullptr);
  KSPSetType(ksp, KSPCG);
  KSPSetTolerances(ksp, 1e-8, 1e-50, PETSC_DEFAULT, 1000);
  PC pc;
  KSPGetPC(ksp, &pc);
  PCSetType(pc, PCMG);
  PCMGSetLevels(pc, levels, nullptr);
  PCMGSetGalerkin(pc, PC_MG_GALERKIN_BOTH);  // coarse operators as the 2D solve makes them
  KSPSetFromOptions(ksp);
  KSPSolve(ksp, nullptr, nullptr);
  PoissonCost c;
  c.cpu_seconds = cpu_seconds() - t0;
  c.seconds = seconds_since(w0);
  PetscInt its = 0;
  KSPGetIterationNumber(ksp, &its);
  c.iterations = static_cast<int>(its);
  KSPDestroy(&ksp);
  DMDestroy(&da);
  return c;
}

}  // namespace nlrheo::bench
