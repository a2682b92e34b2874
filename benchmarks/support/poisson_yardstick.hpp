#pragma once
// The yardstick of the 2D benchmark (issue 29): one PETSc multigrid Poisson solve on the DMDA a
// field2d solve of the same grid uses, so that a nonlinear solve's cost reads as "so many
// Poisson solves".
namespace nlrheo::bench {

struct PoissonCost {
  double cpu_seconds = 0;  ///< operators, multigrid set-up and the solve (DMDA creation excluded)
  double seconds = 0;      ///< the same, wall time (what 2 ranks divide; their CPU time counts MPI's polling)
  int iterations = 0;      ///< CG iterations to rtol 1e-8
};

/// -Laplacian u = 1 on an n_x x n_z node grid (spacings h_x, h_z), u = 0 on the non-periodic
/// sides; CG + PCMG with Galerkin coarse operators (as the 2D solve), PETSc's default smoothers.
/// Collective over PETSC_COMM_WORLD (initialises PETSc if needed).
PoissonCost poisson_yardstick(int n_x, int n_z, bool periodic_x, bool periodic_z, double h_x, double h_z,
                              int levels);

}  // namespace nlrheo::bench
