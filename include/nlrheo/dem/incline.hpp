#pragma once
/// A layer of grains down a rough incline as a DEM scene: `[scene] geometry = "incline"`
/// (GDR MiDi 2004; Silbert et al. 2003; docs/scenes.md#dem-incline).
///
/// Geometry: periodic in x (period incline.L_x), a rough base of glued grains whose surface is
/// at z = 0 (the shear cell's wall constructions: walls.construction "row" with walls.spacing
/// and walls.roughness, or "amorphous"), a free surface, no top wall. Gravity g at angle theta
/// from the normal: each free grain feels m g (sin theta, -cos theta), x pointing downslope.
/// The base never moves (WallMode::kFixed); gravity is the kernel's external load, so shear-cell
/// scenes compute none of it.
///
/// Units: d = rho = g = 1 (time sqrt(d/g), velocity sqrt(g d), stress rho g d). The contact
/// stiffness is k_n = dem.kn_over_P * rho g h d: the base pressure phi rho g h cos theta is
/// ~0.8 of that scale at the angles that flow, so kn_over_P keeps the meaning it has in the
/// shear cell (k_n relative to the confining pressure), and a thickness scan keeps the same
/// rigidity at the base. theta does not enter k_n, so a stopping protocol that lowers theta
/// keeps the same grains.
///
/// Scene keys besides the shear cell's [dem] (all but dem.N's pairing with cell.*), [walls]
/// construction/spacing/roughness/amorphous_thickness, [run] and [measure] keys:
///   [incline] theta (required) in (0, 60) [degrees]
///             L_x (required) [d], >= 3
///             h [d] in [2, 1000]: thickness, sets N = 0.81 L_x h / <a> (a = grain area), or
///             dem.N instead (h then follows from N the same way)
///             theta_start [degrees], t_start [sqrt(d/g)] (both or neither): the first t_start
///             of the run are at theta_start, the rest at theta; t_start <= run.t_transient.
///             The stopping protocol: a layer set flowing at theta_start, then lowered to theta
///             stops or keeps flowing (docs/scenes.md#dem-incline)
///             stop_ke (1e-4) > 0: kinetic energy per free grain [m g d, m the mean grain mass]
///             below which the layer counts as at rest
///             stop_time (20) > 0 [sqrt(d/g)]: the layer has stopped when its kinetic energy
///             stayed below stop_ke at every sample of the last stop_time of the averaging
///             window (which must be at least that long)
/// Not allowed: cell.*, walls.U_w/tau/P_w/normal_control, buffer.g, init.lammps_data.
#include <cstdint>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

struct InclineScene {
  /// The keys the incline shares with the shear cell ([dem], base shape, [run], [measure]),
  /// with H = h, Delta = 0, mode = WallMode::kFixed and P_w = h (the stiffness scale rho g h).
  ShearCellScene grains;
  double theta = 0;        ///< degrees
  double theta_start = 0;  ///< degrees; equal to theta when not given
  double t_start = 0;      ///< time at theta_start
  double h = 0;            ///< nominal thickness [d]
  double L_x = 0;          ///< period [d]
  double stop_ke = 1e-4, stop_time = 20;
};

/// True when the scene asks for the incline ([scene] geometry = "incline"); reads the key only
/// when present, so shear-cell scenes (and their run.json) are as before. InputError for any
/// other value than "shear_cell" or "incline".
bool scene_is_incline(ParamReader& reader);

/// Reads and validates the incline's keys (InputError naming key, value and rule).
InclineScene read_incline_scene(ParamReader& reader);

/// Either geometry's scene in the shear cell's terms (the incline's InclineScene::grains): what
/// callers need that only plan or cost DEM runs (`nlrheo pipeline`). Does not call finish().
ShearCellScene read_dem_scene(ParamReader& reader, const std::filesystem::path& scene_dir);

/// A fresh layer: the shear cell's random sequential addition of the free grains above the
/// scene's base (its bottom wall), shifted so the base surface is at z = 0; no top wall. The
/// grains rain onto the base during the transient. Deterministic for a seed.
State prepare_incline_packing(const InclineScene& s);

/// Gravity at angle theta [degrees] on the free grains of s, as external loads (system.hpp).
struct GravityLoad {
  std::vector<double> fx, fz, tq;
};
GravityLoad gravity_load(const State& s, double theta_deg);

/// What the incline watches at every sample of the averaging window: the kinetic energy per
/// free grain (translation + rotation, in m g d) for the stop test, and the flow rate
/// q = sum_i a_i v_x,i / L_x [sqrt(g d) d] (area-weighted: rho = 1) per averaging block.
class InclineMonitor {
 public:
  InclineMonitor() = default;
  InclineMonitor(double stop_ke, int blocks, std::uint64_t total_samples, double mean_grain_mass);
  void sample(const System& sys, double t);
  /// run.json's "incline" section (besides the profile-derived numbers job code adds).
  nlohmann::json summary(double t_end, double stop_time) const;
  bool stopped(double t_end, double stop_time) const;
  std::vector<double> serialize() const;
  static InclineMonitor deserialize(const std::vector<double>& d);

 private:
  double stop_ke_ = 0, m_mean_ = 1;
  int blocks_ = 1;
  std::uint64_t total_ = 1, samples_ = 0;
  double below_since_ = -1;  ///< time of the first sample of the current stretch below stop_ke
  double ke_last_ = 0, ke_max_ = 0;
  std::vector<double> q_sum_, ke_sum_;
  std::vector<std::uint64_t> count_;
};

}  // namespace nlrheo::dem
