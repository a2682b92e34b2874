#pragma once
/// The typed continuum scene: what `nlrheo solve` (and sweeps) compute.
///
/// Built from TOML by `read_scene`, which validates every value (InputError naming key, value
/// and rule) and rejects unknown keys. Units: d = rho = 1; stresses in the scene's own unit
/// (P_b for the shear cell), time in d sqrt(rho/P).
///
/// Keys:
///   [scene]    geometry = "shear_cell" | "slab" | "incline" | "annulus" | "chute" | "planar_gravity"
///   [rheology] law = "power" (mu_c, b, alpha) | "jop" (mu_s, mu_2, I_0); nu
///              or model = "ngf" with A, mu_s, b (nonlocal granular fluidity; default model "gradient")
///   [cell]     H, Delta, P_b, P_w, and Y_b or U_w   the paper's shear cell, z in [-H/2-Delta, H/2+Delta]
///              pressure_profile = "file.csv"   measured P(z) instead of the analytic buffer profile:
///                   columns z (from the cell centre) and P, or z and sigma_zz (an `nlrheo dem`
///                   profiles.csv works as is); path relative to the scene file. P > 0, z strictly
///                   increasing, inside [-L, L], >= 2 rows. Linear interpolation, constant beyond
///                   the table's ends. P_b then defaults to the table's P(0) (it sets tau =
///                   Y_b mu_c P_b) and P_w is not read (an error if given).
///   [slab]     L, P, and Y or U_w                   uniform stress, z in [0, L]
///   [incline]  h, theta (degrees), phi              gravity-driven layer on a rough base, z in [0, h],
///                                                   P = phi cos(theta) (h - z) (units rho g d), Y = tan(theta)/mu_c
///   [annulus]  R_i, R_o, P, and Y_i or U_i          annular Couette, r in [R_i, R_o], tau ~ 1/r^2, uniform P;
///                                                   outer wall fixed, inner wall moving (bottom = inner, top = outer)
///   [chute]    W, P, Y_w                            vertical chute, z in [-W/2, W/2], tau linear across the gap
///   [planar_gravity] L, P_top, phi_g, and Y_top or U_w   plane shear under gravity: P = P_top + phi_g (L - z),
///                                                   uniform tau, top wall moving, bottom fixed
///   [boundary.bottom], [boundary.top]
///              type = "dirichlet" (key I >= 0; I = 0 is a no-flow wall) | "local" (I = factor I_loc(Y)
///                   at the wall; key factor, default 1)
///                   | "neumann" (dI/dn = 0)
///              Under NGF the same types act on the fluidity g: "dirichlet" takes key g >= 0 instead
///              of I (g = 0, the default on the incline's base, is a no-flow wall), "local" is
///              g = factor g_loc(wall stress), "neumann" is dg/dn = 0 (docs/scenes.md#ngf).
///   [grid]     n                               grid points (>= 3), uniform
///   [solver]   scheme = "compact4" | "compact6" | "second_order"; tolerance; max_iterations;
///              pseudo_time = "auto" | "always" | "never"; verbose
///
/// Velocity control (U_w / U_i instead of the Y key): the shear stress becomes an unknown fixed
/// by the wall velocity; the summary reports tau and the resulting Y.
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/rheology/friction_law.hpp"
#include "nlrheo/scene/geometries/annulus.hpp"
#include "nlrheo/scene/geometries/chute.hpp"
#include "nlrheo/scene/geometries/incline.hpp"
#include "nlrheo/scene/geometries/planar_gravity.hpp"
#include "nlrheo/scene/geometries/shear_cell.hpp"
#include "nlrheo/scene/geometries/slab.hpp"
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {
class ParamReader;

enum class BoundaryType { Dirichlet, Local, Neumann };
/// compact6: compact4 plus a deferred correction of Numerov's h^6 truncation term (sixth order,
/// see discretization1d.hpp), with a sixth-order velocity quadrature.
enum class Scheme { SecondOrder, Compact4, Compact6 };
enum class PseudoTimeMode { Auto, Always, Never };

struct BoundaryCondition {
  BoundaryType type = BoundaryType::Local;
  double I = 0;       ///< for Dirichlet; 0 is a no-flow wall (the solver's s = ln I is then -inf there)
  double factor = 1;  ///< for local: I = factor I_loc(Y) (a controlled perturbation of the wall)
  double g = 0;       ///< NGF's Dirichlet fluidity (the gradient model's I is then unused)
};

/// The 1D geometries, one file each (scene/geometries/; the contract is in geometry.hpp). A new
/// geometry is one more struct here and its two files.
using GeometryParams =
    std::variant<ShearCellParams, SlabParams, InclineParams, AnnulusParams, ChuteParams, PlanarGravityParams>;

struct SolverOptions {
  Scheme scheme = Scheme::Compact4;
  double tolerance = 1e-13;  ///< on the max-norm of the scaled residual (O(1) terms)
  int max_iterations = 50;
  PseudoTimeMode pseudo_time = PseudoTimeMode::Auto;
  bool verbose = false;
};

/// The largest h^2/(12 nu) accepted for the compact4 (Numerov) scheme: its rows stay positive
/// below 1, the margin is for Newton. read_scene refuses a finer nu for the grid, and the forward
/// models of calibration refuse it rather than solve it wrongly.
inline constexpr double kCompact4Limit = 0.75;

struct Scene {
  GeometryParams geometry;  ///< the shear cell unless [scene] geometry says otherwise
  Rheology rheology;
  /// Velocity control: the wall velocity to reach (U_w; U_i for the annulus). The geometry's Y
  /// key then only seeds the search for the stress.
  std::optional<double> U_target;
  BoundaryCondition bottom, top;
  int n = 1001;
  SolverOptions solver;

  /// The geometry's parameters; std::bad_variant_access if the scene is another geometry.
  template <class G>
  G& as() {
    return std::get<G>(geometry);
  }
  template <class G>
  const G& as() const {
    return std::get<G>(geometry);
  }
  template <class G>
  bool is() const {
    return std::holds_alternative<G>(geometry);
  }
};

/// Peak bytes of `nlrheo solve` on a 1D grid of n nodes, outputs included: measured peak RSS
/// (compact4, Y_b = 0.9) 37 MB at n = 1e4, 106 MB at 2e5, 493 MB at 1e6, i.e. 460 bytes per node
/// above a base; 600 per node leaves room for the other schemes and CVODE's work. read_scene
/// refuses a grid.n beyond the memory the process can have (core/memory.hpp).
inline constexpr std::uint64_t kSolve1DBytesPerNode = 600;
inline constexpr std::uint64_t solve1d_bytes(long long n) {
  return (64ull << 20) + static_cast<std::uint64_t>(n) * kSolve1DBytesPerNode;
}

/// Builds and validates the scene. Does not call `finish()`: the caller does, after any other
/// reads (so a command may add keys of its own).
Scene read_scene(ParamReader& p);

/// The stress parameter of a scene (Y_b, Y, Y_i, Y_w, Y_top; theta for the incline): the field
/// is proportional to it (the incline's is not), which is what velocity control and sweeps vary.
double& stress_parameter(Scene& scene);
double stress_parameter(const Scene& scene);
/// The scene key of that parameter, e.g. "cell.Y_b".
std::string stress_parameter_key(const GeometryParams& g);

/// Grid and stress field of a scene. For the shear cell P(z) is the hydrostatic integral of the
/// buffer forcing (docs/physics.md#pressure-profile): P(z) = P_w + (P_b - P_w) F(z)/F(0).
StressField1D build_stress_field(const Scene& scene);

/// The Y of the bulk region whose relaxation length the summary reports (Y_b, Y, Y_i, ...).
double bulk_Y(const Scene& scene);

const char* to_string(BoundaryType t);
const char* to_string(Scheme s);
/// The [scene] geometry value, e.g. "shear_cell".
const char* to_string(const GeometryParams& g);

}  // namespace nlrheo
