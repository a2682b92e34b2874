#pragma once
/// The typed continuum scene: what `nlrheo solve` (and sweeps) compute.
///
/// Built from TOML by `read_scene`, which validates every value (InputError naming key, value
/// and rule) and rejects unknown keys. Units: d = rho = 1; stresses in the scene's own unit
/// (P_b for the shear cell), time in d sqrt(rho/P).
///
/// Keys:
///   [scene]    geometry = "shear_cell" | "slab"
///   [rheology] law = "power" (mu_c, b, alpha) | "jop" (mu_s, mu_2, I_0); nu
///   [cell]     H, Delta, Y_b, P_b, P_w        shear cell of Bouzid et al. (2013), z in [-H/2-Delta, H/2+Delta]
///   [slab]     L, Y, P                         uniform stress, z in [0, L]
///   [boundary.bottom], [boundary.top]
///              type = "dirichlet" (key I > 0) | "local" (I = I_loc(Y) at the wall) | "neumann" (dI/dz = 0)
///   [grid]     n                               grid points (>= 3), uniform
///   [solver]   scheme = "compact4" | "second_order"; tolerance; max_iterations;
///              pseudo_time = "auto" | "always" | "never"; verbose
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo {
class ParamReader;

enum class Geometry { ShearCell, Slab };
enum class BoundaryType { Dirichlet, Local, Neumann };
enum class Scheme { SecondOrder, Compact4 };
enum class PseudoTimeMode { Auto, Always, Never };

struct BoundaryCondition {
  BoundaryType type = BoundaryType::Local;
  double I = 0;  ///< for Dirichlet
};

/// The paper's shear cell: bulk |z| < H/2 at pressure P_b, buffers of width Delta next to walls at P_w.
struct ShearCellParams {
  double H = 45, Delta = 5, Y_b = 0.9, P_b = 1, P_w = 0.6;
  double half_width() const { return H / 2 + Delta; }  ///< L: walls at z = +-L
};

struct SlabParams {
  double L = 20, Y = 1.1, P = 1;
};

struct SolverOptions {
  Scheme scheme = Scheme::Compact4;
  double tolerance = 1e-13;  ///< on the max-norm of the scaled residual (O(1) terms)
  int max_iterations = 50;
  PseudoTimeMode pseudo_time = PseudoTimeMode::Auto;
  bool verbose = false;
};

struct Scene {
  Geometry geometry = Geometry::ShearCell;
  Rheology rheology;
  ShearCellParams cell;
  SlabParams slab;
  BoundaryCondition bottom, top;
  int n = 1001;
  SolverOptions solver;
};

/// Builds and validates the scene. Does not call `finish()`: the caller does, after any other
/// reads (so a command may add keys of its own).
Scene read_scene(ParamReader& p);

/// The applied stress field on the grid: everything the solver needs that does not change
/// between iterations, computed once.
struct StressField1D {
  std::vector<double> z, P, Y, mu_a;  ///< mu_a = tau/P = mu_c Y
  double tau = 0;                      ///< shear stress (uniform across the gap)
  double h = 0;                        ///< grid spacing
};

/// Grid and stress field of a scene. For the shear cell P(z) is the hydrostatic integral of the
/// buffer forcing (PHYSICS.md): P(z) = P_w + (P_b - P_w) F(z)/F(0).
StressField1D build_stress_field(const Scene& scene);

/// Shear-cell pressure profile (exposed for tests and for the DEM comparison).
double shear_cell_pressure(const ShearCellParams& c, double z);

const char* to_string(BoundaryType t);
const char* to_string(Scheme s);
const char* to_string(Geometry g);

}  // namespace nlrheo
