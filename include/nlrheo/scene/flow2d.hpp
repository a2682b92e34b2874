#pragma once
/// Coupled anti-plane flows: momentum balance solved together with the non-local law (issue 27).
///
/// One velocity component v on a 2D cross-section (x, z), lithostatic pressure, the shear-stress
/// vector aligned with the shear-rate vector gamma_dot = c grad v:
///
///   tau = P mu gamma_dot / |gamma_dot|,     sum over the cross-section:  div_c tau + f = 0,
///
/// with mu = |tau|/P given by the non-local law (docs/physics.md#coupled-flows):
///   gradient (Bouzid et al. 2013): mu = mu(I) (1 - nu Laplacian(I)/I),  I = |gamma_dot|/sqrt(P)
///   NGF (Henann & Kamrin 2013):    |gamma_dot| = g mu,  A^2 Laplacian(g) = |mu - mu_s| (g - g_loc)
///
/// Geometries (units d = rho = g = 1):
///   split_bottom  axisymmetric (x = r, z): v = omega, v_theta = r omega, c = r; the balance is
///                 (1/r^2) d_r(r^2 tau_r) + d_z tau_z = 0 (no body force), P = phi (H - z). The disc
///                 r < R_s of the bottom turns at Omega, the rest of the bottom and the cylinder r = R
///                 are at rest; free surface z = H. R_i > 0 puts an inner cylinder turning with the
///                 disc (a regular axis at R_i = 0). drive = "inner_cylinder": the inner cylinder
///                 alone turns and the bottom is stress free; gravity = false: uniform P. With both,
///                 the flow is the 1D annulus' (the reduction test).
///   channel       (x = y, z) across a channel inclined at theta, v = u (down the slope), c = 1,
///                 f = phi sin(theta), P = phi cos(theta) (h - z); rough no-slip base, sidewalls
///                 no-slip or with Coulomb friction |tau| = mu_w P; free surface z = h. Symmetric
///                 about y = W/2: the half 0 < y < W/2 is solved.
///
/// Keys (every one read through ParamReader; unknown keys are errors):
///   [scene]        geometry = "split_bottom" | "channel"
///   [rheology]     as in 1D (gradient: law, mu_c, b, alpha | mu_s, mu_2, I_0; nu > 0; or NGF)
///   [split_bottom] R_s, R (> R_s), H, Omega (> 0), phi (0.6), R_i (0; < R_s), split_width (1 d:
///                  the disc's edge, where Omega falls linearly to 0; 0 is a sharp split, NGF only),
///                  drive = "disc" | "inner_cylinder" (R_i > 0; R_s not read), gravity (true),
///                  P (1; the uniform pressure when gravity = false)
///   [channel]      theta (degrees), W, h, phi (0.6), sidewalls = "no_slip" | "friction", mu_w
///   [grid]         split_bottom: n_r, n_z; channel: n_y (cells across the whole width W, even),
///                  n_z. Cells, each one an unknown point at its centre.
///   [boundary.<wall>]  the non-local field's wall condition (I for the gradient law, g for NGF):
///                  type = "neumann" (default) | "dirichlet" (I or g = number >= 0) | "local"
///                  walls: split_bottom bottom, surface, cylinder (and inner when R_i > 0);
///                  channel base, surface, sidewalls
///   [solver]       tolerance (max |R|, 1e-10), max_iterations (60), verbose
#include <array>
#include <string>
#include <vector>

#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo {
class ParamReader;

enum class FlowGeometry { SplitBottom, Channel };
const char* to_string(FlowGeometry g);

/// The four sides of the cross-section, in grid order (x = r or y across, z up).
enum class FlowSide { Left = 0, Right = 1, Bottom = 2, Top = 3 };

/// How a side acts on the velocity.
enum class VelocityWall {
  Fixed,     ///< no slip: v = the face's wall value
  Free,      ///< no stress through it (free surface, symmetry plane, axis)
  Friction,  ///< Coulomb sliding: tau . n = -mu_w P sign(v) (channel sidewalls)
};

/// The non-local field's condition on one side (I for the gradient law, g for NGF).
struct FieldWall {
  enum class Type { Neumann, Dirichlet, Local } type = Type::Neumann;
  double value = 0;  ///< dirichlet: I or g on the wall (0 is a no-flow wall)
};

struct FlowWall {
  std::string name;  ///< the scene's name for it ("bottom", "cylinder", "sidewalls", ...)
  VelocityWall velocity = VelocityWall::Free;
  FieldWall field;
};

/// The Newton step's linear solve (docs/numerics.md#coupled-flows): `auto` takes the iterative
/// one for NGF on levels of >= kIterativeCells cells (each started from a coarser level's or a
/// neighbouring value's solution) and LU otherwise; `lu` takes LU everywhere.
enum class FlowLinear { Auto, LU };
inline constexpr std::size_t kIterativeCells = 8192;

struct FlowSolverOptions {
  double tolerance = 1e-10;  ///< on max |R| (every row dimensionless, terms of order one)
  int max_iterations = 60;
  bool verbose = false;
  FlowLinear linear = FlowLinear::Auto;
  /// One line per finished grid level through trace() (not a scene key: `nlrheo solve` sets it
  /// when stderr is a terminal, since a fine or failing solve can take minutes).
  bool progress = false;
};

/// Everything the coupled solver needs, computed once from the scene.
struct FlowScene {
  FlowGeometry geometry = FlowGeometry::Channel;
  Rheology rheology;
  FlowSolverOptions solver;
  std::array<FlowWall, 4> walls;  ///< indexed by FlowSide

  // The solved rectangle [x0, x1] x [0, z1] and its cells.
  int n_x = 0, n_z = 0;
  double x0 = 0, x1 = 0, z1 = 0, h_x = 0, h_z = 0;
  std::vector<double> x, z;  ///< cell centres
  std::vector<double> P;     ///< pressure per cell, index j * n_x + i
  double P_slope = 0;        ///< -dP/dz (P is lithostatic, zero at the surface z1)
  double P_uniform = 0;      ///< gravity off: the uniform pressure (0: lithostatic)
  double body_force = 0;     ///< f in the balance (channel: phi sin theta; split bottom: 0)
  bool polar = false;        ///< split bottom: x is r, c = r, the balance and Laplacian are axisymmetric

  /// Wall velocity of each bottom face (split bottom: Omega on the disc, 0 beyond), of the
  /// left and right sides (one value each) and the scale of v (Omega, or a velocity scale).
  std::vector<double> bottom_velocity;
  double left_velocity = 0, right_velocity = 0;
  double velocity_scale = 1;
  /// Velocity unknown: v itself (channel) or logistic, v = Omega (1 + tanh phi)/2 (split bottom),
  /// so that both the turning core and the resting outside keep their creep to full precision.
  bool logistic_velocity = false;
  double mu_w = 0;  ///< friction walls

  // The geometry's own numbers, for the outputs.
  double R_s = 0, R = 0, R_i = 0, H = 0, Omega = 0;  ///< split bottom
  double split_width = 1;  ///< the disc's edge: Omega falls linearly to 0 over this width (0: sharp)
  bool disc_drive = true;  ///< false: the inner cylinder drives, the bottom is stress free
  double theta = 0, W = 0, h = 0, phi = 0.6;  ///< channel (theta in degrees); phi both
  std::string sidewalls;                      ///< channel
  double split_radius_on_grid = 0;            ///< the face nearest R_s where the disc ends

  std::size_t cells() const { return static_cast<std::size_t>(n_x) * static_cast<std::size_t>(n_z); }
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * n_x + i; }
  const FlowWall& wall(FlowSide s) const { return walls[static_cast<int>(s)]; }
  /// Unknowns per cell: velocity, ln I, mu (gradient) or velocity, ln g (NGF).
  int dof() const { return rheology.is_ngf() ? 2 : 3; }
};

/// The same scene on an n_x by n_z grid (the solver's coarse levels).
FlowScene with_grid(const FlowScene& scene, int n_x, int n_z);

/// The same channel at slope `theta` (degrees): body force, pressure and velocity scale follow.
FlowScene with_slope(const FlowScene& scene, double theta);

/// True when `geometry` (the [scene] geometry string) is one of the coupled flows.
bool is_flow2d_geometry(const std::string& geometry);

/// Reads and validates the scene (everything but [scene] geometry, which the caller read; does
/// not call finish()). Every problem is an InputError naming the key, its value and the rule.
FlowScene read_flow2d(ParamReader& p);

}  // namespace nlrheo
