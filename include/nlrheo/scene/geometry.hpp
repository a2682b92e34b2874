#pragma once
/// What every 1D geometry of a continuum scene provides. Each geometry is one struct in
/// scene/geometries/<name>.hpp with its reader and its stress field in src/scene/geometries/;
/// the variant `GeometryParams` in scene.hpp lists them, and everything else (the scene reader,
/// the grid, sweeps, summaries) reaches a geometry only through this contract
/// (docs/extending.md#a-geometry):
///
///   static constexpr GeometryTraits kTraits     its fixed facts (below)
///   double& stress_parameter()
///   double bulk_Y(double mu_c) const            the Y of the region whose relaxation length is reported
///   void read(GeometryReader&)                  its keys, validated
///   Span span() const                           the domain [z0, z1]
///   void fill(StressField1D&, double mu_c) const   P, mu_a, sign, tau and origin on the grid f.z
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace nlrheo {
class ParamReader;
struct Range;

/// How velocity is integrated from the shear rate.
enum class VelocityOrigin {
  OppositeWalls,  ///< walls at -U_w and +U_w (shear cell, slab)
  FixedBottom,    ///< u = 0 at the bottom (incline base, chute walls, planar gravity)
  FixedOuter,     ///< polar: omega = 0 at the outer wall (annulus)
};

/// The applied stress field on the grid: everything the solver needs that does not change
/// between iterations, computed once.
struct StressField1D {
  std::vector<double> z, P, Y, mu_a;  ///< mu_a = |tau|/P = mu_c Y
  std::vector<double> sign;           ///< direction of the shear rate, +-1 (sign of tau)
  std::vector<double> r;              ///< radius for the polar Laplacian (annulus); empty when planar
  double tau = 0;                     ///< the stress scale: tau (uniform), tau at R_i, or tau at the wall
  double h = 0;                       ///< grid spacing
  VelocityOrigin origin = VelocityOrigin::OppositeWalls;
};

/// The fixed facts of a geometry, what the scene reader needs before it reads its keys.
struct GeometryTraits {
  const char* name;                    ///< the [scene] geometry value
  const char* table;                   ///< its TOML table ("cell" for the shear cell)
  const char* stress_key;              ///< the key (in that table) of the stress parameter: the Y that
                                       ///< sweeps and velocity control vary
  const char* velocity_key = nullptr;  ///< the wall-velocity key of velocity control, or none
  const char* bottom_wall;             ///< the default [boundary.bottom] type
  const char* top_wall;                ///< the default [boundary.top] type
  bool polar = false;                  ///< polar Laplacian with r = z (second-order scheme only)
  bool symmetric = false;              ///< the grid is mirrored about z = 0 (a node at 0 for odd n)
};

struct Span {
  double z0, z1;
};

/// The reading context a geometry's `read` gets: the scene reader, the law's limits, and the
/// rules every geometry shares (ranges, stress or velocity control, the law's largest stress ratio).
class GeometryReader {
 public:
  GeometryReader(ParamReader& p, std::string table, double mu_c, double mu_max,
                 std::optional<double>& U_target)
      : p_(p), table_(std::move(table)), mu_c_(mu_c), mu_max_(mu_max), U_target_(U_target) {}

  ParamReader& params() { return p_; }
  double mu_c() const { return mu_c_; }
  bool velocity_control() const { return U_target_.has_value(); }
  /// "table.name"
  std::string key(const char* name) const { return table_ + "." + name; }

  /// A length (> 0, or >= 0 when `allow_zero`), within ranges::kLength; required without fallback.
  double length(const char* name, std::optional<double> fallback = std::nullopt, bool allow_zero = false);
  /// A stress or weight scale (> 0, or >= 0 when `allow_zero`), within ranges::kScale.
  double scale(const char* name, std::optional<double> fallback = std::nullopt, bool allow_zero = false);
  /// Exactly one of the stress key (> 0) and the velocity key: stress control sets Y, velocity
  /// control records the target wall velocity and seeds Y for the stress search.
  void stress_or_velocity(const char* stress_name, const char* velocity_name, double& Y);
  /// The scene's largest stress ratio must stay below the law's mu_2 (Jop), else no steady flow.
  void below_mu_max(const char* name, double mu) const;
  [[noreturn]] void fail(const char* name, const std::string& rule) const;

 private:
  double number(const char* name, std::optional<double> fallback, bool allow_zero, const Range& range);
  ParamReader& p_;
  std::string table_;
  double mu_c_, mu_max_;
  std::optional<double>& U_target_;
};

}  // namespace nlrheo
