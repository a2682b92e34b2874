#pragma once
/// The 2D continuum scene: a rectangle [0, L_x] x [0, L_z] under a given stress field.
///
/// The non-local law Y = mu(I)/mu_c (1 - nu d^2 Laplacian(I)/I) (Bouzid et al., PRL 111,
/// 238301, 2013) is solved for I(x, z) with the applied stress ratio mu_a(x, z) = tau/P.
/// Units: d = rho = 1, stresses in the scene's pressure unit, time d sqrt(rho/P).
///
/// Keys (every one read through ParamReader; unknown keys are errors):
///   [scene]    geometry = "field2d"
///   [rheology] as in 1D (law, mu_c, b, alpha | mu_s, mu_2, I_0; nu)
///   [field2d]  L_x, L_z > 0
///              stress field, one of
///                tau = EXPR and P = EXPR             (expressions in x, z; numbers accepted)
///                mu_a = EXPR [, P = EXPR (default 1)]
///                file = "grid.csv"  columns x, z and mu_a [, P] or tau, P on a rectilinear grid
///                                   (any resolution, bilinear interpolation; path relative to the scene)
///              velocity = "none" | "antiplane"   anti-plane shear u_y(x, z): grad u_y is gamma_dot
///              direction = EXPR   angle (radians, from the x axis) of the shear-stress vector
///                                 (tau_yx, tau_yz); default "pi/2" (shear across z, as the paper's cell)
///   [grid]     n_x, n_z >= 3   nodes per direction (periodic: spacing L/n, else L/(n - 1))
///   [boundary.left|right|bottom|top]
///              type = "dirichlet" (I = number or EXPR, > 0) | "local" (I = I_loc(Y), needs Y > 1)
///                   | "neumann" (dI/dn = 0) | "periodic" (left with right, bottom with top)
///   [solver]   tolerance (max |R|, default 1e-11), max_iterations, pseudo_time = auto|always|never,
///              preconditioner = "auto" | "mg" | "hypre" | "gamg" | "ilu" | "lu", ksp_rtol,
///              grid_sequence (default true), certifying_step (default true),
///              coarse_operators = "auto" | "galerkin" | "rediscretised", verbose
///
/// Expressions are muparser syntax (sin, exp, tanh, ^, ?: ...; erf and erfc added) in x and z,
/// with the constants pi, L_x, L_z and mu_c (the law's critical friction). Corners belong to the bottom/top side
/// when both adjacent sides fix I.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo {
class ParamReader;

enum class Boundary2DType { Dirichlet, Local, Neumann, Periodic };
enum class Side { Left = 0, Right = 1, Bottom = 2, Top = 3 };
const char* to_string(Boundary2DType t);
const char* to_string(Side s);

struct Boundary2D {
  Boundary2DType type = Boundary2DType::Local;
  std::string I_expression;  ///< dirichlet: the expression (or number) for I
};

enum class Preconditioner { Auto, GAMG, MG, Hypre, ILU, LU };
const char* to_string(Preconditioner p);

struct Solver2DOptions {
  double tolerance = 1e-11;  ///< on max |R| of the scaled residual (O(1) terms)
  int max_iterations = 50;
  enum class PseudoTime { Auto, Always, Never } pseudo_time = PseudoTime::Auto;
  /// auto (measured, benchmarks/RESULTS.md): geometric multigrid on the DMDA when the grid
  /// coarsens at least twice (N intervals divisible by 4), else hypre BoomerAMG.
  Preconditioner preconditioner = Preconditioner::Auto;
  /// Relative tolerance of each linear solve (GMRES). Newton's own test decides convergence;
  /// 1e-5 keeps its 3 steps on the fine grid of a sequence (1e-8 cost 15 % more, same steps).
  double ksp_rtol = 1e-5;
  /// Newton on the grids of every other node first, coarsest up, each from the one below
  /// (docs/numerics.md#grid-sequencing): the fine grid then needs 2-3 Newton steps.
  bool grid_sequence = true;
  /// Newton's last step must be this small (2-norm) to converge; not a scene key: the grid
  /// sequence loosens it on its coarse grids, whose answer is only a guess.
  double max_final_step = 1e-6;
  /// Once max|R| meets the tolerance, the step that checks the last step's size reuses the
  /// last Jacobian and preconditioner, at the same ksp_rtol (docs/numerics.md#certifying-step).
  bool certifying_step = true;
  /// Multigrid's coarse operators: Galerkin products P^T J P, or the law's Jacobian on each
  /// coarse grid at the injected iterate; auto: Galerkin on one rank, rediscretised on more
  /// (measured, docs/numerics.md#coarse-operators).
  enum class CoarseOperators { Auto, Galerkin, Rediscretised } coarse_operators = CoarseOperators::Auto;
  bool verbose = false;
  /// Every field equal (a 2D solver context reuses its objects only then, solve2d.hpp).
  bool operator==(const Solver2DOptions&) const = default;
};

/// The applied field on the grid, computed once. Node (i, j) is at index j * n_x + i.
struct StressField2D {
  int n_x = 0, n_z = 0;
  double L_x = 0, L_z = 0, h_x = 0, h_z = 0;
  bool periodic_x = false, periodic_z = false;
  std::vector<double> x, z;        ///< node coordinates (n_x and n_z)
  std::vector<double> P, mu_a, Y;  ///< per node; Y = mu_a/mu_c
  std::vector<double> direction;   ///< per node, radians (anti-plane only; else empty)
  /// ln I imposed at fixed (dirichlet/local) boundary nodes, NaN elsewhere.
  std::vector<double> s_fixed;
  std::size_t size() const { return static_cast<std::size_t>(n_x) * static_cast<std::size_t>(n_z); }
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * n_x + i; }
};

struct Scene2D {
  Rheology rheology;
  std::array<Boundary2D, 4> sides;  ///< indexed by Side
  std::string stress_source;        ///< "tau/P", "mu_a" or "file:<path>"
  bool antiplane = false;
  Solver2DOptions solver;
  StressField2D field;
  const Boundary2D& side(Side s) const { return sides[static_cast<int>(s)]; }
};

/// Reads and validates [field2d], [grid], [boundary.*], [rheology] and [solver], evaluates the
/// stress field and the boundary values on the grid (so every problem is reported before any
/// output). Does not read [scene] (the caller dispatched on it) nor call finish().
Scene2D read_scene2d(ParamReader& p);

/// Evaluates muparser expressions in (x, z). Throws InputError naming `key` on a bad expression.
class Expression2D {
 public:
  Expression2D(const std::string& text, const std::string& key, double L_x, double L_z, double mu_c);
  ~Expression2D();
  Expression2D(const Expression2D&) = delete;
  Expression2D& operator=(const Expression2D&) = delete;
  double operator()(double x, double z) const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace nlrheo
