#pragma once
/// The paper's shear cell as a DEM scene (Bouzid et al., PRL 111, 238301, 2013; docs/physics.md#shear-cell).
///
/// Geometry (units d = rho = 1, P = P_w): periodic in x with period L_x; the bulk |z| < H/2,
/// buffers H/2 < |z| < H/2 + Delta, the wall surfaces nominally at z = -+(H/2 + Delta). Each
/// wall is one layer of glued grains (diameters as the free grains', spacing ~1 d, centres
/// 0.5 d behind the surface). By default the bottom wall is fixed in z and the top wall carries
/// the normal load P_w L_x and moves freely in z; walls.normal_control = "both" loads both.
///
/// Scene keys (all read through ParamReader; units in brackets):
///   [dem]    N (2000; or from cell.L_x), mu_p (0.4) >= 0, e (0.9) in (0, 1],
///            kn_over_P (1e4) > 0, n_c (50) >= 10, or dt (instead of n_c, <= t_c/10), seed (1),
///            damp_t (0) >= 0: tangential dashpot as a fraction of the normal one (system.hpp),
///            polydispersity (0.2) in [0, 0.4]: diameters of free and wall grains uniform in
///            [1 - w, 1 + w] d (the paper's "+-20 %")
///   [cell]   H (45) > 0, Delta (5) >= 0, L_x (instead of N) [d]
///   [walls]  U_w [sqrt(P/rho)] or tau [P] (exactly one), P_w (1) > 0 [P],
///            spacing (optional, in [1, 1.55 (1 - w)/0.8]) [d]: centre spacing of the wall grains;
///            absent: about 1 d (touching grains, a shallow bumpiness). Wider spacing seats free
///            grains between wall grains: rougher walls (frictionless grains slip on the default)
///            normal_control ("top"): "top" = the bottom wall is fixed in z and the top wall
///            carries P_w; "both" = both walls carry P_w and move oppositely in z, so the cell
///            stays centred on the buffer forcing (fixed at +-(H + Delta)/2) when it dilates
///            roughness (optional, >= 0, sqrt(spacing^2 + roughness^2) within spacing's bound) [d]: each wall
///            grain set back from the surface by a random depth in [0, roughness]; absent: 0
///            construction ("row"): "row" = the wall above; "amorphous" = a slab cut from a
///            sheared packing of the same grains, glued (walls.hpp); spacing and roughness are
///            then not allowed, nor init.lammps_data
///            amorphous_thickness (2.5, in [2, 5], amorphous only) [d]: the slab's thickness
///   [buffer] g (0) >= 0 [P/(rho d)]
///   [init]   lammps_data: start from a LAMMPS data file (types 1 free, 2 bottom, 3 top wall)
///   [run]    t_transient (200) >= 0, t_average (400) > 0, sample_every (0.1) > 0,
///            checkpoint_every (100; 0 = only at the end and on a signal)  [d sqrt(rho/P)];
///            or steps (run exactly that many steps; t_average is then not allowed)
///   [measure] bin (0.5) in [0.01, 0.5] [d], blocks (10) >= 2, mu_c used for
///            Y = |sigma_xz|/(mu_c sigma_zz): default paper_mu_c(dem.mu_p), the paper's 0.094 for
///            mu_p = 0 and 0.267 for mu_p = 0.4; required for any other mu_p,
///            wall_series (false): also write walls.csv, the wall stresses every sample (job.hpp)
/// Upper bounds no physical scene reaches (lengths, times, k_n/P, U_w, ...) are in
/// core/value_ranges.hpp, with the reason for each; buffer.g is at most 10 P_w there.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

struct ShearCellScene {
  long long N = 2000;
  double mu_p = 0.4, e = 0.9, kn_over_P = 1e4, n_c = 50, dt = 0;  ///< dt = 0: from n_c
  double damp_t = 0;
  double polydispersity = 0.2;  ///< w: diameters uniform in [1 - w, 1 + w] d (dem.polydispersity)
  std::uint64_t seed = 1;
  double H = 45, Delta = 5, L_x = 0;
  WallMode mode = WallMode::kVelocity;
  double U_w = 0, tau = 0, P_w = 1;
  double wall_spacing = 1;           ///< d; walls.spacing
  double wall_roughness = 0;         ///< d; walls.roughness (0: a flat row of centres)
  bool both_walls_normal = false;    ///< walls.normal_control = "both" (default "top")
  bool amorphous_walls = false;      ///< walls.construction = "amorphous" (default "row")
  double amorphous_thickness = 2.5;  ///< d; walls.amorphous_thickness
  double g = 0;
  std::filesystem::path lammps_data;  ///< empty: prepare a packing
  double t_transient = 200, t_average = 400, sample_every = 0.1, checkpoint_every = 100;
  long long steps = 0;  ///< > 0: run exactly this many steps
  double bin = 0.5;
  int blocks = 10;
  double mu_c = 0;
  bool wall_series = false;  ///< measure.wall_series: write walls.csv

  double half_gap() const { return 0.5 * H + Delta; }  ///< L = H/2 + Delta
};

/// Reads and validates the DEM keys. Relative paths (init.lammps_data) are taken relative to
/// `scene_dir`. InputError names key, value and rule. Does not call finish().
ShearCellScene read_shear_cell_scene(ParamReader& reader, const std::filesystem::path& scene_dir);

/// The paper's mu_c (Bouzid et al. 2013) for the grain frictions it ran: 0.094 at mu_p = 0,
/// 0.267 at mu_p = 0.4; none for any other mu_p (compared exactly: the scene's "0.4" always
/// reads as the same double, and a grain of another friction has no paper value).
std::optional<double> paper_mu_c(double mu_p);

/// Mean area of a free grain, pi <d^2>/4 with d uniform in [1 - w, 1 + w] (w = polydispersity).
double mean_grain_area(double polydispersity);
/// Packing fraction assumed when L_x is derived from N (or N from L_x): a sheared 2D
/// polydisperse packing under P_w at k_n/P = 1e4 sits at phi ~ 0.80-0.83.
constexpr double kPhiEstimate = 0.81;

/// Box period in x for the scene (from N, or the given L_x).
double box_length(const ShearCellScene& s);

/// A fresh packing: free grains placed by random sequential addition (no overlaps, packing
/// fraction ~0.5) above the bottom wall, small random velocities; the top wall starts just
/// above the grains and compacts them under P_w during the transient. Deterministic for a seed.
State prepare_packing(const ShearCellScene& s);

/// Reorders the free grains of a fresh state (no forces, no neighbour list yet) by rows of
/// 1.5 d in z, then x, for memory locality and for thread partitions that are slabs.
void sort_for_locality(State& s);

/// Shifts every grain in z so that the mean centres of the two walls straddle z = 0. With
/// walls.normal_control = "both" the walls move as z_top = -z_bottom about their initial
/// mid-plane, which must therefore start at the centre of the buffer forcing.
void centre_between_walls(State& s);

ContactParams contact_params(const ShearCellScene& s);
Drive drive(const ShearCellScene& s);

/// The contact time of the lightest pair the scene's polydispersity allows (dem/system.hpp's t_c
/// for two grains of diameter 1 - w), before any packing exists: for the reader's dt rule and
/// the pipeline's cost estimate.
double lightest_pair_contact_time(const ShearCellScene& s);

/// Shortest contact time of a state (two lightest free grains) for the scene's k_n and e.
double shortest_contact_time(const State& state, const ContactParams& c);

/// Keys the reader records in every resolved scene (run.json) that were added after runs had
/// been made without them, each with the value those runs had implicitly: the default, which is
/// the physics they ran (damp_t = 0 is the kernel without a tangential dashpot, the only one there
/// was). A resolved scene that lacks such a key is the same scene as one giving it this value;
/// the pipeline uses this when it checks a run folder before reusing it. Keys read only when
/// given (walls.spacing, dem.polydispersity, ...) need no entry: they stay absent.
struct KeyAddedLater {
  const char* key;  ///< "section.key"
  double value;
};
inline constexpr KeyAddedLater kKeysAddedLater[] = {{"dem.damp_t", 0.0}};

}  // namespace nlrheo::dem
