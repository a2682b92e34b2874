// Newton2D::integrate_gradient: the anti-plane velocity as the least-squares potential of the
// shear-rate field, a Poisson problem on the DMDA of the Newton solve (CG + GAMG). Its operator
// depends on the grid alone, so it and the set-up CG + GAMG are made at the first call and kept
// (a sweep's values share them, docs/numerics.md#solver-context); each call assembles its
// right-hand side.
#include <cmath>

#include "newton2d_impl.hpp"

namespace nlrheo {

double Newton2D::integrate_gradient(const std::vector<double>& gx, const std::vector<double>& gz,
                                    std::vector<double>& u) {
  auto& m = *impl_;
  const StressField2D& f = m.disc->field();
  const double wx = 1 / (f.h_x * f.h_x), wz = 1 / (f.h_z * f.h_z);
  auto wrap = [](int i, int n) { return (i + n) % n; };
  // Oriented edge a -> b along x (b = a + 1) or z: d = h * average of the gradient component.
  auto dx = [&](int i, int j) {
    return f.h_x * 0.5 * (gx[f.index(i, j)] + gx[f.index(wrap(i + 1, f.n_x), j)]);
  };
  auto dz = [&](int i, int j) {
    return f.h_z * 0.5 * (gz[f.index(i, j)] + gz[f.index(i, wrap(j + 1, f.n_z))]);
  };
  const bool has_e_edge_at_end = f.periodic_x, has_n_edge_at_end = f.periodic_z;

  const bool build = !m.poisson_ksp;
  if (build) NLRHEO_PETSC(DMCreateMatrix(m.da, m.poisson.out()));
  Mat A = m.poisson;
  petsc::Handle<Vec> b, x;
  NLRHEO_PETSC(DMCreateGlobalVector(m.da, b.out()));
  NLRHEO_PETSC(VecDuplicate(b, x.out()));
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
      if (build) NLRHEO_PETSC(MatSetValuesStencil(A, 1, &row, k, cols, vals, INSERT_VALUES));
      rhs[j][i] = r;
    }
  NLRHEO_PETSC(DMDAVecRestoreArray(m.da, b, &rhs));
  if (build) {
    NLRHEO_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
    NLRHEO_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
    NLRHEO_PETSC(MatNullSpaceCreate(m.comm, PETSC_TRUE, 0, nullptr, m.poisson_constants.out()));
    NLRHEO_PETSC(MatSetNullSpace(A, m.poisson_constants));
    PC pc;
    NLRHEO_PETSC(KSPCreate(m.comm, m.poisson_ksp.out()));
    NLRHEO_PETSC(KSPSetOperators(m.poisson_ksp, A, A));
    NLRHEO_PETSC(KSPSetType(m.poisson_ksp, KSPCG));
    NLRHEO_PETSC(KSPGetPC(m.poisson_ksp, &pc));
    NLRHEO_PETSC(PCSetType(pc, PCGAMG));
    NLRHEO_PETSC(KSPSetTolerances(m.poisson_ksp, 1e-12, 1e-300, PETSC_DEFAULT, 2000));
  }
  // The normal equations are consistent; round-off is not.
  NLRHEO_PETSC(MatNullSpaceRemove(m.poisson_constants, b));
  NLRHEO_PETSC(KSPSolve(m.poisson_ksp, b, x));  // GAMG is set up at the first solve only (A is unchanged)
  NLRHEO_PETSC(MatNullSpaceRemove(m.poisson_constants, x));  // zero mean
  u.assign(f.size(), 0.0);
  m.gather(x, u);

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
