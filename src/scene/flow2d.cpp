// The coupled anti-plane scenes (split_bottom, channel): keys, validation, the grid of cells and
// what stays fixed during the solve (pressure, wall velocities). The equations: flow2d.hpp.
#include "nlrheo/scene/flow2d.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/memory.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/value_ranges.hpp"

namespace nlrheo {

const char* to_string(FlowGeometry g) { return g == FlowGeometry::SplitBottom ? "split_bottom" : "channel"; }

bool is_flow2d_geometry(const std::string& geometry) {
  return geometry == "split_bottom" || geometry == "channel";
}

namespace {

constexpr double kDeg = M_PI / 180;

int read_cells(ParamReader& p, const std::string& key) {
  const long long n = p.get_int(key);
  if (n < 4) p.fail(key, "must be >= 4 (cells)");
  if (n > 16384) p.fail(key, "must be <= 16384 (cells)");
  return static_cast<int>(n);
}

// [boundary.<name>]: the non-local field's condition on that wall. The value key is the
// field's own name (I for the gradient law, g for NGF), as in 1D.
FieldWall read_field_wall(ParamReader& p, const std::string& name, const Rheology& rh) {
  const std::string prefix = "boundary." + name;
  FieldWall w;
  const std::string type =
      p.get_choice(prefix + ".type", {"neumann", "dirichlet", "local"}, std::string("neumann"));
  if (type == "dirichlet") {
    w.type = FieldWall::Type::Dirichlet;
    const std::string key = prefix + (rh.is_ngf() ? ".g" : ".I");
    w.value = p.get(key, rules::non_negative);
    if (w.value > 1e3) p.fail(key, "must be <= 1e3 (an inertial number or fluidity of order 1 at most)");
  } else if (type == "local") {
    w.type = FieldWall::Type::Local;
  }
  return w;
}

void read_split_bottom(ParamReader& p, FlowScene& s) {
  s.disc_drive =
      p.get_choice("split_bottom.drive", {"disc", "inner_cylinder"}, std::string("disc")) == "disc";
  s.R = p.get("split_bottom.R", rules::positive, ranges::kLength);
  s.H = p.get("split_bottom.H", rules::positive, ranges::kLength);
  s.Omega = p.get("split_bottom.Omega", rules::positive, ranges::kScale);
  s.phi = p.get("split_bottom.phi", 0.6, rules::positive);
  if (s.phi > 1) p.fail("split_bottom.phi", "must be in (0, 1] (a solid fraction)");
  if (!p.get_bool("split_bottom.gravity", true)) s.P_uniform = p.get("split_bottom.P", 1.0, rules::positive);
  s.R_i = p.get("split_bottom.R_i", 0.0, rules::non_negative);
  if (s.disc_drive) {
    s.R_s = p.get("split_bottom.R_s", rules::positive, ranges::kLength);
    s.split_width = p.get("split_bottom.split_width", 1.0, rules::non_negative);
    if (s.split_width == 0 && !s.rheology.is_ngf())
      p.fail("split_bottom.split_width",
             "must be > 0 under the gradient law: at a sharp split the shear rate diverges and mu(I)(1 - nu "
             "Laplacian(I)/I) turns negative within sqrt(nu) of it (docs/physics.md#coupled-flows)");
    if (!(s.R > s.R_s)) p.fail("split_bottom.R", fmt::format("must be > R_s = {}", s.R_s));
    if (!(s.R_i < s.R_s)) p.fail("split_bottom.R_i", fmt::format("must be < R_s = {}", s.R_s));
    if (!(s.split_width < 2 * std::min(s.R_s - s.R_i, s.R - s.R_s)))
      p.fail("split_bottom.split_width", "must be below twice the distance from R_s to R_i and to R");
  } else {
    if (!(s.R_i > 0)) p.fail("split_bottom.R_i", "must be > 0 when split_bottom.drive = \"inner_cylinder\"");
    if (!(s.R > s.R_i)) p.fail("split_bottom.R", fmt::format("must be > R_i = {}", s.R_i));
    s.R_s = s.R_i;  // no disc: the whole bottom rests (and is stress free)
  }
  if (s.R_i == 0 && !s.rheology.is_ngf())
    p.fail("split_bottom.R_i",
           "must be > 0 under the gradient law: the Laplacian of |gamma_dot| has no regular solution at an "
           "axis, where the shear rate vanishes (docs/physics.md#coupled-flows); NGF takes R_i = 0");
  s.n_x = read_cells(p, "grid.n_r");
  s.n_z = read_cells(p, "grid.n_z");
  s.polar = true;
  s.logistic_velocity = true;
  s.x0 = s.R_i, s.x1 = s.R, s.z1 = s.H;
  s.velocity_scale = s.Omega;
  s.walls[int(FlowSide::Left)] = {
      s.R_i > 0 ? "inner" : "axis", s.R_i > 0 ? VelocityWall::Fixed : VelocityWall::Free, {}};
  s.walls[int(FlowSide::Right)] = {"cylinder", VelocityWall::Fixed, {}};
  s.walls[int(FlowSide::Bottom)] = {"bottom", s.disc_drive ? VelocityWall::Fixed : VelocityWall::Free, {}};
  s.walls[int(FlowSide::Top)] = {"surface", VelocityWall::Free, {}};
  s.left_velocity = s.Omega, s.right_velocity = 0;
}

// What the channel's slope sets besides P (set_grid): the body force and the velocity scale.
void set_slope(FlowScene& s, double theta) {
  s.theta = theta;
  const double th = s.theta * kDeg;
  s.body_force = s.phi * std::sin(th);
  // Velocity scale of the guess and of the pseudo-time rows: Bagnold's surface speed at I = 0.1.
  s.velocity_scale = std::max(1e-3, 0.1 * std::sqrt(s.phi * std::cos(th)) * std::pow(s.h, 1.5));
}

void read_channel(ParamReader& p, FlowScene& s) {
  s.theta = p.get_double("channel.theta");
  if (!(s.theta > 0 && s.theta < 90)) p.fail("channel.theta", "must be in (0, 90) degrees");
  const double mu_max = max_friction(s.rheology.law);
  if (!s.rheology.is_ngf() && std::tan(s.theta * kDeg) >= mu_max)
    p.fail("channel.theta",
           fmt::format("tan(theta) = {:.6g} must stay below the law's largest friction mu_2 = {:.6g}",
                       std::tan(s.theta * kDeg), mu_max));
  s.W = p.get("channel.W", rules::positive, ranges::kLength);
  s.h = p.get("channel.h", rules::positive, ranges::kLength);
  s.phi = p.get("channel.phi", 0.6, rules::positive);
  if (s.phi > 1) p.fail("channel.phi", "must be in (0, 1] (a solid fraction)");
  s.sidewalls = p.get_choice("channel.sidewalls", {"no_slip", "friction"}, std::string("no_slip"));
  if (s.sidewalls == "friction") {
    s.mu_w = p.get("channel.mu_w", rules::positive);
    if (s.mu_w > 10) p.fail("channel.mu_w", "must be <= 10 (a wall friction coefficient)");
  }
  const int n_y = read_cells(p, "grid.n_y");
  if (n_y % 2 != 0) p.fail("grid.n_y", fmt::format("{} must be even (the half 0 < y < W/2 is solved)", n_y));
  s.n_x = n_y / 2;
  s.n_z = read_cells(p, "grid.n_z");
  s.x0 = 0, s.x1 = s.W / 2, s.z1 = s.h;
  set_slope(s, s.theta);
  s.walls[int(FlowSide::Left)] = {"sidewalls", s.mu_w > 0 ? VelocityWall::Friction : VelocityWall::Fixed, {}};
  s.walls[int(FlowSide::Right)] = {"centre", VelocityWall::Free, {}};
  s.walls[int(FlowSide::Bottom)] = {"base", VelocityWall::Fixed, {}};
  s.walls[int(FlowSide::Top)] = {"surface", VelocityWall::Free, {}};
}

void read_solver(ParamReader& p, FlowSolverOptions& o) {
  o.tolerance = p.get("solver.tolerance", o.tolerance, rules::positive);
  if (o.tolerance >= 1) p.fail("solver.tolerance", "must be < 1 (max |R| of rows with terms of order one)");
  const long long it = p.get_int("solver.max_iterations", o.max_iterations);
  if (it < 1 || it > 10000) p.fail("solver.max_iterations", "must be in [1, 10000]");
  o.max_iterations = static_cast<int>(it);
  o.verbose = p.get_bool("solver.verbose", false);
  o.linear =
      p.get_choice("solver.linear", {"auto", "lu"}, "auto") == "lu" ? FlowLinear::LU : FlowLinear::Auto;
}

// The cells of an n_x by n_z grid and what is fixed on them (pressure, the bottom's wall
// velocities). Returns the face index where the split-bottom's disc ends (0 for a channel).
int set_grid(FlowScene& s, int n_x, int n_z) {
  s.n_x = n_x, s.n_z = n_z;
  s.h_x = (s.x1 - s.x0) / s.n_x, s.h_z = s.z1 / s.n_z;
  s.x.resize(s.n_x), s.z.resize(s.n_z);
  for (int i = 0; i < s.n_x; ++i) s.x[i] = s.x0 + (i + 0.5) * s.h_x;
  for (int j = 0; j < s.n_z; ++j) s.z[j] = (j + 0.5) * s.h_z;
  s.P_slope = s.P_uniform > 0 ? 0.0 : (s.polar ? s.phi : s.phi * std::cos(s.theta * kDeg));
  s.P.resize(s.cells());
  for (int j = 0; j < s.n_z; ++j)
    for (int i = 0; i < s.n_x; ++i)
      s.P[s.index(i, j)] = s.P_uniform > 0 ? s.P_uniform : s.P_slope * (s.z1 - s.z[j]);
  s.bottom_velocity.assign(s.n_x, 0.0);
  if (!s.polar || !s.disc_drive) return 0;
  // The disc's edge: a linear ramp from Omega to 0 over split_width centred on R_s, evaluated at
  // each bottom face's centre; a sharp split (width 0) ends at the face nearest R_s (reported as
  // split_radius_on_grid).
  const int k = std::clamp(static_cast<int>(std::lround((s.R_s - s.x0) / s.h_x)), 1, s.n_x - 1);
  s.split_radius_on_grid = s.x0 + k * s.h_x;
  for (int i = 0; i < s.n_x; ++i) {
    if (s.split_width > 0)
      s.bottom_velocity[i] =
          s.Omega * std::clamp((s.R_s + 0.5 * s.split_width - s.x[i]) / s.split_width, 0.0, 1.0);
    else s.bottom_velocity[i] = i < k ? s.Omega : 0.0;
  }
  return static_cast<int>(std::lround((s.R_s - s.x0) / s.h_x));
}

}  // namespace

FlowScene with_grid(const FlowScene& scene, int n_x, int n_z) {
  FlowScene s = scene;
  set_grid(s, n_x, n_z);
  return s;
}

FlowScene with_slope(const FlowScene& scene, double theta) {
  FlowScene s = scene;
  set_slope(s, theta);
  set_grid(s, s.n_x, s.n_z);
  return s;
}

FlowScene read_flow2d(ParamReader& p) {
  FlowScene s;
  const std::string geometry = p.get_string("scene.geometry");
  s.geometry = geometry == "split_bottom" ? FlowGeometry::SplitBottom : FlowGeometry::Channel;
  s.rheology = read_rheology(p);
  if (!s.rheology.is_ngf() && !(s.rheology.nu > 0))
    p.fail("rheology.nu",
           "must be > 0 in a coupled flow: the local law (nu = 0) leaves I undefined where "
           "the material does not flow (docs/physics.md#coupled-flows)");
  if (s.geometry == FlowGeometry::SplitBottom) read_split_bottom(p, s);
  else read_channel(p, s);
  if (static_cast<double>(s.n_x) * s.n_z * s.dof() > 2e8)
    p.fail(s.polar ? "grid.n_r" : "grid.n_y", "too many unknowns (cells x fields must stay below 2e8)");
  // The direct solve's factors grow as u log2(u) for u unknowns (measured peaks: 128 MB at 65536
  // unknowns, 429 MB at 262144; benchmarks/RESULTS.md#coupled-flows): refused before anything is
  // allocated when they cannot fit.
  const double u = static_cast<double>(s.n_x) * s.n_z * s.dof();
  if (const std::string why = memory_shortfall(static_cast<std::uint64_t>((64 << 20) + 80 * u * std::log2(u)),
                                               "80 log2(u) bytes per unknown u of the direct solve");
      !why.empty())
    p.fail(s.polar ? "grid.n_r" : "grid.n_y", why);
  // Wall conditions of the non-local field, by the walls' names (a wall that is not there, the
  // axis or the channel's centre plane, has none).
  for (FlowWall& w : s.walls)
    if (w.name != "axis" && w.name != "centre") w.field = read_field_wall(p, w.name, s.rheology);
  if (s.polar && s.wall(FlowSide::Bottom).field.type == FieldWall::Type::Dirichlet)
    p.fail("boundary.bottom.type",
           "dirichlet is not allowed on the split-bottom's bottom: the velocity jumps "
           "at the split point, where the shear rate cannot be imposed (neumann or local)");
  read_solver(p, s.solver);

  const int k_split = set_grid(s, s.n_x, s.n_z);
  if (s.polar && s.disc_drive && (k_split < 1 || k_split >= s.n_x))
    p.fail("grid.n_r",
           fmt::format("{} cells put no face between R_i and R near R_s: refine the grid", s.n_x));
  return s;
}

}  // namespace nlrheo
