// The PETSc-free parts of the field2d solve (solve2d.hpp, newton2d.hpp): the status names, the
// initial guess and the preconditioner rule (summaries report it). The solve itself is in the
// PETSc module (solve2d.cpp, newton2d.cpp; solvers/petsc_module.hpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include "nlrheo/solvers/newton2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"

namespace nlrheo {

const char* to_string(Status2D s) {
  switch (s) {
    case Status2D::Flowing: return "flowing";
    case Status2D::Static: return "static";
    case Status2D::Failed: return "failed";
  }
  return "?";
}

namespace {
constexpr double kNegInf = -std::numeric_limits<double>::infinity();
/// Floor of the guess where nothing reaches (I = e^-690 ~ 1e-300): still a finite ln I.
constexpr double kGuessFloor = -690.0;
}  // namespace

std::vector<double> initial_guess2d(const Scene2D& scene) {
  return initial_guess2d(scene.rheology, scene.field);
}

std::vector<double> initial_guess2d(const Rheology& rheology, const StressField2D& f) {
  const double nu = rheology.nu;
  const std::size_t N = f.size();
  std::vector<double> s(N, kNegInf), seed(N, kNegInf), decay_x(N), decay_z(N);
  for (std::size_t k = 0; k < N; ++k) {
    if (!std::isnan(f.s_fixed[k])) seed[k] = f.s_fixed[k];
    else if (f.Y[k] > 1) seed[k] = std::log(I_loc_of(rheology.law, f.mu_a[k]));
    const double rate = std::sqrt(std::max(1 - f.Y[k], 0.0) / nu);  // ln I falls by this per unit length
    decay_x[k] = f.h_x * rate;
    decay_z[k] = f.h_z * rate;
  }
  s = seed;
  // Fast sweeping (four orderings, twice): s = max(seed, neighbour - local decay), the 2D
  // version of the 1D guess's WKB continuation into creeping regions.
  auto relax = [&](int i, int j) {
    const std::size_t k = f.index(i, j);
    if (!std::isnan(f.s_fixed[k])) return;
    double best = s[k];
    auto from = [&](int ii, int jj, double d) {
      if (f.periodic_x) ii = (ii + f.n_x) % f.n_x;
      if (f.periodic_z) jj = (jj + f.n_z) % f.n_z;
      if (ii < 0 || ii >= f.n_x || jj < 0 || jj >= f.n_z) return;
      best = std::max(best, s[f.index(ii, jj)] - d);
    };
    from(i - 1, j, decay_x[k]), from(i + 1, j, decay_x[k]), from(i, j - 1, decay_z[k]),
        from(i, j + 1, decay_z[k]);
    s[k] = best;
  };
  for (int pass = 0; pass < 2; ++pass)
    for (int order = 0; order < 4; ++order) {
      const bool fx = order & 1, fz = order & 2;
      for (int jj = 0; jj < f.n_z; ++jj)
        for (int ii = 0; ii < f.n_x; ++ii) relax(fx ? f.n_x - 1 - ii : ii, fz ? f.n_z - 1 - jj : jj);
    }
  for (auto& v : s) v = std::max(v, kGuessFloor);
  return s;
}

// Declared in newton2d_impl.hpp (the multigrid set-up uses it too).
int mg_levels(int n, bool periodic) {
  int m = periodic ? n : n - 1, levels = 1;
  while (m % 2 == 0 && m / 2 >= 4) m /= 2, ++levels;
  return levels;
}

int multigrid_levels(const StressField2D& f) {
  return std::min(mg_levels(f.n_x, f.periodic_x), mg_levels(f.n_z, f.periodic_z));
}

Preconditioner resolve_preconditioner(const StressField2D& f, Preconditioner choice, bool with_dm) {
  const int levels = multigrid_levels(f);
  // Measured (benchmarks/RESULTS.md, 64^2 .. 2048^2): MG with Galerkin coarse operators is the
  // cheapest per unknown where the grid coarsens; BoomerAMG is close and takes any grid.
  if (choice == Preconditioner::Auto)
    choice = (with_dm && levels >= 3) ? Preconditioner::MG : Preconditioner::Hypre;
  if (choice == Preconditioner::MG && (!with_dm || levels < 2)) choice = Preconditioner::Hypre;
  return choice;
}

std::vector<double> secant_start(const std::vector<double>& s1, double v1, const std::vector<double>& s2,
                                 double v2, double v) {
  if (s1.size() != s2.size() || v1 == v2) return s2;
  const double t = (v - v2) / (v2 - v1);
  std::vector<double> s(s2.size());
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = s2[i] + t * (s2[i] - s1[i]);
  return s;
}

}  // namespace nlrheo
