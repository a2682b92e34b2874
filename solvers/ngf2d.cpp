// The 2D NGF solve (include/nlrheo/solvers/ngf2d.hpp; docs/physics.md#ngf).
#include "nlrheo/solvers/ngf2d.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <Eigen/SparseLU>

#include "nlrheo/solvers/discretization2d.hpp"
#include "nlrheo/solvers/newton2d.hpp"

namespace nlrheo {

namespace {

// Neighbour index along one direction: periodic wrap, or the mirror node at a Neumann side.
int neighbour(int i, int n, bool periodic) {
  if (periodic) return (i + n) % n;
  if (i < 0) return 1;
  if (i >= n) return n - 2;
  return i;
}

}  // namespace

Solution2D solve_ngf_scene2d(const Scene2D& scene, bool on_world) {
  const auto t0 = std::chrono::steady_clock::now();
  const StressField2D& f = scene.field;
  const NgfParams& ngf = scene.rheology.ngf;
  const auto N = static_cast<Eigen::Index>(f.size());
  Solution2D sol;
  sol.field = &f;
  sol.newton.converged = true;
  // Rows scaled as the gradient model's (discretization2d.hpp): k = 1/(1/h_x^2 + 1/h_z^2), so
  // an x-independent field gives w_z times the 1D second-order row, and the same solution.
  const double ix = 1 / (f.h_x * f.h_x), iz = 1 / (f.h_z * f.h_z), k = 1 / (ix + iz);
  const double wx = k * ix, wz = k * iz;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(5 * N));
  Eigen::VectorXd rhs(N);
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const std::size_t node = f.index(i, j);
      const auto row = static_cast<Eigen::Index>(node);
      if (!std::isnan(f.s_fixed[node])) {
        // A fixed side's I (dirichlet expression, or I_loc for "local") is the wall shear rate:
        // g = I sqrt(P)/mu; for "local" that is g_loc of the wall stress.
        entries.emplace_back(row, row, 1.0);
        rhs(row) = std::exp(f.s_fixed[node]) * std::sqrt(f.P[node]) / f.mu_a[node];
        continue;
      }
      const double kk = k * ngf.inverse_xi2(f.mu_a[node]);
      auto add = [&](int ci, int cj, double v) {
        entries.emplace_back(row, static_cast<Eigen::Index>(f.index(ci, cj)), v);  // duplicates are summed
      };
      add(neighbour(i + 1, f.n_x, f.periodic_x), j, wx);
      add(neighbour(i - 1, f.n_x, f.periodic_x), j, wx);
      add(i, neighbour(j + 1, f.n_z, f.periodic_z), wz);
      add(i, neighbour(j - 1, f.n_z, f.periodic_z), wz);
      add(i, j, -2.0 - kk);  // -2 (w_x + w_z), w_x + w_z = 1
      rhs(row) = -kk * ngf.g_loc(f.mu_a[node], f.P[node]);
    }
  Eigen::SparseMatrix<double> M(N, N);
  M.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(M);
  Eigen::VectorXd g;
  if (lu.info() == Eigen::Success) g = lu.solve(rhs);
  bool finite = lu.info() == Eigen::Success;
  for (Eigen::Index r = 0; finite && r < N; ++r) finite = std::isfinite(g(r));
  sol.method = "ngf_direct";
  if (!finite) {
    sol.status = Status2D::Failed;
    sol.newton.converged = false;
    sol.message =
        fmt::format("NGF: the sparse LU solve of the fluidity equation failed ({})", lu.lastErrorMessage());
    sol.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return sol;
  }
  sol.newton.residual_norm = (M * g - rhs).lpNorm<Eigen::Infinity>();
  sol.I.resize(f.size()), sol.gamma_dot.resize(f.size()), sol.g.resize(f.size());
  bool any = false;
  for (std::size_t n = 0; n < f.size(); ++n) {
    const double gn = g(static_cast<Eigen::Index>(n));
    sol.g[n] = gn;
    sol.gamma_dot[n] = gn * f.mu_a[n];
    sol.I[n] = f.P[n] > 0 ? sol.gamma_dot[n] / std::sqrt(f.P[n]) : 0.0;
    any = any || gn > 0;
  }
  sol.status = any ? Status2D::Flowing : Status2D::Static;
  sol.message = fmt::format("NGF: one sparse LU solve ({} unknowns), max|R| = {:.2e}{}", N,
                            sol.newton.residual_norm, any ? "" : ": g = 0 everywhere");
  if (scene.antiplane && any) {
    // The velocity potential is the gradient model's Poisson solve (PETSc), on the mapped law.
    const auto disc = make_discretization2d(scene.rheology, f);
    Newton2D poisson(*disc, scene.solver, on_world);
    sol.ranks = poisson.ranks();
    std::vector<double> gx(f.size()), gz(f.size());
    for (std::size_t n = 0; n < f.size(); ++n) {
      gx[n] = sol.gamma_dot[n] * std::cos(f.direction[n]);
      gz[n] = sol.gamma_dot[n] * std::sin(f.direction[n]);
    }
    sol.velocity_mismatch = poisson.integrate_gradient(gx, gz, sol.u);
  }
  sol.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sol;
}

}  // namespace nlrheo
