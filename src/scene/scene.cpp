#include "nlrheo/scene/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/param_reader.hpp"
#include "nlrheo/scene/value_ranges.hpp"

namespace nlrheo {

const char* to_string(BoundaryType t) {
  switch (t) {
    case BoundaryType::Dirichlet: return "dirichlet";
    case BoundaryType::Local: return "local";
    case BoundaryType::Neumann: return "neumann";
  }
  return "?";
}
const char* to_string(Scheme s) {
  switch (s) {
    case Scheme::SecondOrder: return "second_order";
    case Scheme::Compact4: return "compact4";
    case Scheme::Compact6: return "compact6";
  }
  return "?";
}
const char* to_string(Geometry g) {
  switch (g) {
    case Geometry::ShearCell: return "shear_cell";
    case Geometry::Slab: return "slab";
    case Geometry::Incline: return "incline";
    case Geometry::Annulus: return "annulus";
    case Geometry::Chute: return "chute";
    case Geometry::PlanarGravity: return "planar_gravity";
  }
  return "?";
}

const char* stress_parameter_key(Geometry g) {
  switch (g) {
    case Geometry::ShearCell: return "cell.Y_b";
    case Geometry::Slab: return "slab.Y";
    case Geometry::Incline: return "incline.theta";
    case Geometry::Annulus: return "annulus.Y_i";
    case Geometry::Chute: return "chute.Y_w";
    case Geometry::PlanarGravity: return "planar_gravity.Y_top";
  }
  return "?";
}

double& stress_parameter(Scene& s) {
  switch (s.geometry) {
    case Geometry::ShearCell: return s.cell.Y_b;
    case Geometry::Slab: return s.slab.Y;
    case Geometry::Incline: return s.incline.theta;  // not proportional: no velocity control
    case Geometry::Annulus: return s.annulus.Y_i;
    case Geometry::Chute: return s.chute.Y_w;
    case Geometry::PlanarGravity: return s.gravity.Y_top;
  }
  return s.cell.Y_b;
}
double stress_parameter(const Scene& s) { return stress_parameter(const_cast<Scene&>(s)); }

double bulk_Y(const Scene& s) {
  if (s.geometry == Geometry::Incline)
    return std::tan(s.incline.theta * M_PI / 180) / critical_friction(s.rheology.law);
  return stress_parameter(s);
}

namespace {

// Largest h^2/(12 nu) accepted for the compact scheme (positivity needs < 1; margin for Newton).
constexpr double kCompact4Limit = 0.75;

BoundaryCondition read_boundary(ParamReader& p, const std::string& side, const std::string& fallback,
                                bool ngf) {
  const std::string prefix = "boundary." + side;
  BoundaryCondition bc;
  const std::string type = p.get_choice(prefix + ".type", {"dirichlet", "local", "neumann"}, fallback);
  // The Dirichlet value is I for the gradient model and the fluidity g for NGF: the other key is refused.
  if (ngf && p.has(prefix + ".I"))
    p.fail(prefix + ".I", "is a gradient-model wall value; under rheology.model = \"ngf\" give the fluidity g");
  if (!ngf && p.has(prefix + ".g"))
    p.fail(prefix + ".g", "is an NGF wall value (fluidity); needs rheology.model = \"ngf\"");
  if (type == "dirichlet" && ngf) {
    bc.type = BoundaryType::Dirichlet;
    bc.g = p.non_negative(prefix + ".g", fallback == "dirichlet" ? p.get_double(prefix + ".g", 0.0)
                                                                 : p.get_double(prefix + ".g"));
  } else if (type == "dirichlet") {
    bc.type = BoundaryType::Dirichlet;
    // I = 0 is a no-flow wall (the incline's rough base is the default one).
    bc.I = p.non_negative(prefix + ".I", fallback == "dirichlet" ? p.get_double(prefix + ".I", 0.0)
                                                                 : p.get_double(prefix + ".I"));
  } else if (type == "local") {
    bc.type = BoundaryType::Local;
    bc.factor = p.positive(prefix + ".factor", p.get_double(prefix + ".factor", 1.0));
  } else {
    bc.type = BoundaryType::Neumann;
  }
  return bc;
}

/// cell.pressure_profile: columns z and P (or sigma_zz), path relative to the scene file.
void read_pressure_profile(ParamReader& p, ShearCellParams& c) {
  const std::string key = "cell.pressure_profile";
  std::filesystem::path path(p.get_string(key));
  const std::filesystem::path source(p.source_name());
  std::error_code ec;
  if (path.is_relative() && std::filesystem::is_regular_file(source, ec)) path = source.parent_path() / path;
  io::CsvTable t;
  try {
    t = io::read_csv(path);
  } catch (const InputError& e) {
    p.fail(key, fmt::format("cannot read the pressure table '{}': {}", path.string(), e.what()));
  }
  auto column = [&](const std::string& name) -> const std::vector<double>* {
    for (std::size_t k = 0; k < t.names.size(); ++k)
      if (t.names[k] == name) return &t.columns[k];
    return nullptr;
  };
  const std::vector<double>* z = column("z");
  const std::vector<double>* P = column("P");
  if (P == nullptr) P = column("sigma_zz");
  if (z == nullptr || P == nullptr) {
    std::string have;
    for (const auto& n : t.names) have += (have.empty() ? "" : ", ") + n;
    p.fail(key, fmt::format("'{}' needs columns z and P (or z and sigma_zz); has: {}", path.string(), have));
  }
  const std::string broken = check_pressure_table(*z, *P, c.half_width());
  if (!broken.empty()) p.fail(key, fmt::format("'{}': {}", path.string(), broken));
  c.pressure_z = *z, c.pressure_P = *P;
}

}  // namespace

std::string check_pressure_table(const std::vector<double>& z, const std::vector<double>& P, double L) {
  if (z.size() != P.size()) return fmt::format("{} z values but {} pressures", z.size(), P.size());
  if (z.size() < 2) return fmt::format("{} rows: need at least 2", z.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (!std::isfinite(z[k]) || !std::isfinite(P[k])) return fmt::format("row {}: non-finite value", k + 1);
    if (!(P[k] > 0)) return fmt::format("row {}: P = {}: must be > 0", k + 1, P[k]);
    if (std::fabs(z[k]) > L * (1 + 1e-12))
      return fmt::format("row {}: z = {}: outside the cell [-L, L], L = H/2 + Delta = {}", k + 1, z[k], L);
    if (k > 0 && !(z[k] > z[k - 1]))
      return fmt::format("row {}: z = {} after {}: z must be strictly increasing", k + 1, z[k], z[k - 1]);
  }
  return {};
}

double interpolate_table(const std::vector<double>& z, const std::vector<double>& v, double x) {
  if (x <= z.front()) return v.front();
  if (x >= z.back()) return v.back();
  const auto k =
      static_cast<std::size_t>(std::upper_bound(z.begin(), z.end(), x) - z.begin());  // z[k-1] <= x < z[k]
  const double t = (x - z[k - 1]) / (z[k] - z[k - 1]);
  return v[k - 1] + t * (v[k] - v[k - 1]);
}

Scene read_scene(ParamReader& p) {
  Scene s;
  const std::string geometry =
      p.get_choice("scene.geometry", {"shear_cell", "slab", "incline", "annulus", "chute", "planar_gravity"},
                   std::string("shear_cell"));
  for (Geometry g : {Geometry::ShearCell, Geometry::Slab, Geometry::Incline, Geometry::Annulus,
                     Geometry::Chute, Geometry::PlanarGravity})
    if (geometry == to_string(g)) s.geometry = g;
  s.rheology = read_rheology(p);
  const double mu_c = critical_friction(s.rheology.law);
  const double mu_max = max_friction(s.rheology.law);

  // Stress control (the Y key) or velocity control (the U key): exactly one of them.
  auto stress_or_velocity = [&](const std::string& Y_key, const std::string& U_key, double& Y) {
    const bool has_Y = p.has(Y_key), has_U = p.has(U_key);
    if (has_Y == has_U)
      p.fail(has_Y ? U_key : Y_key,
             fmt::format("give exactly one of {} (stress control) and {} (velocity control)", Y_key, U_key));
    if (has_Y) {
      Y = p.positive(Y_key, p.get_double(Y_key));
    } else {
      s.U_target = in_range(p, U_key, p.positive(U_key, p.get_double(U_key)), ranges::kScale);
      Y = 1.2;  // a seed for the stress search
    }
  };
  auto below_mu_max = [&](const std::string& key, double mu) {
    if (mu >= mu_max)
      p.fail(key, fmt::format("stress ratio {:.6g} reaches mu_2 = {}: no steady flow", mu, mu_max));
  };

  // The sign rule first (its message as ever), then the range no physical scene leaves.
  auto length = [&](const std::string& key, double v) { return in_range(p, key, v, ranges::kLength); };
  auto scale = [&](const std::string& key, double v) { return in_range(p, key, v, ranges::kScale); };

  switch (s.geometry) {
    case Geometry::ShearCell: {
      auto& c = s.cell;
      c.H = length("cell.H", p.positive("cell.H", p.get_double("cell.H", c.H)));
      c.Delta = length("cell.Delta", p.non_negative("cell.Delta", p.get_double("cell.Delta", c.Delta)));
      if (p.has("cell.pressure_profile")) {
        // Measured P(z): P_b (the stress scale, tau = Y_b mu_c P_b) defaults to the table at z = 0.
        read_pressure_profile(p, c);
        if (p.has("cell.P_w"))
          p.fail("cell.P_w", "not used with cell.pressure_profile (the table gives P at the walls)");
        c.P_b =
            scale("cell.P_b",
                  p.positive("cell.P_b",
                             p.get_double("cell.P_b", interpolate_table(c.pressure_z, c.pressure_P, 0.0))));
        c.P_w = std::min(c.pressure_P.front(), c.pressure_P.back());
        stress_or_velocity("cell.Y_b", "cell.U_w", c.Y_b);
        const double P_min = *std::min_element(c.pressure_P.begin(), c.pressure_P.end());
        if (!s.U_target) below_mu_max("cell.Y_b", c.Y_b * mu_c * c.P_b / P_min);
        break;
      }
      c.P_b = scale("cell.P_b", p.positive("cell.P_b", p.get_double("cell.P_b", c.P_b)));
      c.P_w = scale("cell.P_w", p.positive("cell.P_w", p.get_double("cell.P_w")));
      stress_or_velocity("cell.Y_b", "cell.U_w", c.Y_b);
      if (c.P_w > c.P_b)
        p.fail("cell.P_w",
               fmt::format("must be <= cell.P_b = {} (the buffers raise P towards the bulk)", c.P_b));
      if (!s.U_target) below_mu_max("cell.Y_b", c.Y_b * mu_c * c.P_b / c.P_w);
      break;
    }
    case Geometry::Slab: {
      auto& sl = s.slab;
      sl.L = length("slab.L", p.positive("slab.L", p.get_double("slab.L", sl.L)));
      sl.P = scale("slab.P", p.positive("slab.P", p.get_double("slab.P", sl.P)));
      stress_or_velocity("slab.Y", "slab.U_w", sl.Y);
      if (!s.U_target) below_mu_max("slab.Y", sl.Y * mu_c);
      break;
    }
    case Geometry::Incline: {
      auto& in = s.incline;
      in.h = length("incline.h", p.positive("incline.h", p.get_double("incline.h")));
      in.theta = p.get_double("incline.theta");
      if (!(in.theta > 0 && in.theta < 90)) p.fail("incline.theta", "must be in (0, 90) degrees");
      in.phi = p.get_double("incline.phi", in.phi);
      if (!(in.phi > 0 && in.phi <= 1)) p.fail("incline.phi", "must be in (0, 1]");
      below_mu_max("incline.theta", std::tan(in.theta * M_PI / 180));
      break;
    }
    case Geometry::Annulus: {
      auto& a = s.annulus;
      a.R_i = length("annulus.R_i", p.positive("annulus.R_i", p.get_double("annulus.R_i")));
      a.R_o = p.get_double("annulus.R_o");
      if (!(a.R_o > a.R_i)) p.fail("annulus.R_o", fmt::format("must be > annulus.R_i = {}", a.R_i));
      length("annulus.R_o", a.R_o);
      a.P = scale("annulus.P", p.positive("annulus.P", p.get_double("annulus.P", a.P)));
      stress_or_velocity("annulus.Y_i", "annulus.U_i", a.Y_i);
      if (!s.U_target) below_mu_max("annulus.Y_i", a.Y_i * mu_c);
      break;
    }
    case Geometry::Chute: {
      auto& c = s.chute;
      c.W = length("chute.W", p.positive("chute.W", p.get_double("chute.W")));
      c.P = scale("chute.P", p.positive("chute.P", p.get_double("chute.P", c.P)));
      c.Y_w = p.positive("chute.Y_w", p.get_double("chute.Y_w"));
      below_mu_max("chute.Y_w", c.Y_w * mu_c);
      break;
    }
    case Geometry::PlanarGravity: {
      auto& g = s.gravity;
      g.L = length("planar_gravity.L", p.positive("planar_gravity.L", p.get_double("planar_gravity.L")));
      g.P_top = scale("planar_gravity.P_top",
                      p.positive("planar_gravity.P_top", p.get_double("planar_gravity.P_top", g.P_top)));
      g.phi_g = scale("planar_gravity.phi_g",
                      p.non_negative("planar_gravity.phi_g", p.get_double("planar_gravity.phi_g")));
      stress_or_velocity("planar_gravity.Y_top", "planar_gravity.U_w", g.Y_top);
      if (!s.U_target) below_mu_max("planar_gravity.Y_top", g.Y_top * mu_c);
      break;
    }
  }

  // Defaults: what a user of each geometry expects (rough no-flow base and free surface on an
  // incline, a driven inner and free outer side in the annulus, ...).
  std::string bottom_default = "local", top_default = "local";
  if (s.geometry == Geometry::Incline) bottom_default = "dirichlet", top_default = "neumann";
  if (s.geometry == Geometry::Annulus) top_default = "neumann";
  if (s.geometry == Geometry::PlanarGravity) bottom_default = "neumann";
  s.bottom = read_boundary(p, "bottom", bottom_default, s.rheology.is_ngf());
  s.top = read_boundary(p, "top", top_default, s.rheology.is_ngf());

  const long long n = p.get_int("grid.n", s.n);
  if (n < 3) p.fail("grid.n", "must be >= 3");
  if (n > 100'000'000) p.fail("grid.n", "must be <= 1e8");
  s.n = static_cast<int>(n);

  auto& o = s.solver;
  // Numerov's compact scheme is for I'' = F(z, I); the polar Laplacian has a first-derivative
  // term, so the annulus is second order.
  const bool polar = s.geometry == Geometry::Annulus;
  const std::string scheme = p.get_choice("solver.scheme", {"compact4", "second_order", "compact6"},
                                          std::string(polar ? "second_order" : "compact4"));
  o.scheme = scheme == "compact4"   ? Scheme::Compact4
             : scheme == "compact6" ? Scheme::Compact6
                                    : Scheme::SecondOrder;
  const bool numerov = o.scheme == Scheme::Compact4 || o.scheme == Scheme::Compact6;
  if (polar && numerov)
    p.fail("solver.scheme",
           fmt::format("\"{}\" is not available for the annulus (polar Laplacian); use \"second_order\"",
                       scheme));
  // compact6's correction uses six-point one-sided stencils at the walls.
  if (o.scheme == Scheme::Compact6 && s.n < 7) p.fail("grid.n", "must be >= 7 for \"compact6\"");
  o.tolerance = p.positive("solver.tolerance", p.get_double("solver.tolerance", o.tolerance));
  const long long it = p.get_int("solver.max_iterations", o.max_iterations);
  if (it < 1 || it > 10000) p.fail("solver.max_iterations", "must be in [1, 10000]");
  o.max_iterations = static_cast<int>(it);
  const std::string pt = p.get_choice("solver.pseudo_time", {"auto", "always", "never"}, std::string("auto"));
  o.pseudo_time = pt == "always"  ? PseudoTimeMode::Always
                  : pt == "never" ? PseudoTimeMode::Never
                                  : PseudoTimeMode::Auto;
  o.verbose = p.get_bool("solver.verbose", false);

  // A "local" wall needs flow there: I_loc(Y_wall) > 0.
  const StressField1D f = build_stress_field(s);
  if (numerov && s.rheology.nu > 0 && f.h * f.h / (12 * s.rheology.nu) > kCompact4Limit) {
    // Numerov's off-diagonal weight is 1 - h^2 g/(12 nu) with g <= 1: at h^2/(12 nu) -> 1 the
    // scheme loses positivity (no solution with I > 0) and stiffens badly before that.
    const double h_max = std::sqrt(12 * s.rheology.nu * kCompact4Limit);
    const double span = f.z.back() - f.z.front();
    p.fail("grid.n", fmt::format("grid too coarse for \"{}\": h = {:.4g} d > sqrt(12 nu * {}) = {:.4g} d; "
                                 "use grid.n >= {} or solver.scheme = \"second_order\"",
                                 scheme, f.h, kCompact4Limit, h_max,
                                 static_cast<long long>(std::ceil(span / h_max)) + 1));
  }
  auto check_local = [&](const BoundaryCondition& bc, const std::string& side, double Y) {
    if (bc.type == BoundaryType::Local && !(Y > 1))
      p.fail("boundary." + side + ".type", fmt::format("\"local\" needs Y > 1 at the wall, where Y = {:.6g} "
                                                       "(I_loc = 0); use \"neumann\" or \"dirichlet\"",
                                                       Y));
  };
  check_local(s.bottom, "bottom", f.Y.front());
  check_local(s.top, "top", f.Y.back());
  if (s.U_target && s.geometry != Geometry::ShearCell && s.geometry != Geometry::Slab &&
      s.geometry != Geometry::Annulus && s.geometry != Geometry::PlanarGravity)
    p.fail(stress_parameter_key(s.geometry), "velocity control is not defined for this geometry");
  if (s.U_target && s.rheology.nu == 0)
    p.fail("rheology.nu", "= 0 (local rheology) with velocity control is not supported");
  if (s.rheology.nu == 0 && ((s.bottom.type == BoundaryType::Dirichlet && s.bottom.I > 0) ||
                             (s.top.type == BoundaryType::Dirichlet && s.top.I > 0))) {
    // The local rheology is algebraic: a Dirichlet value could not be honoured.
    p.fail(
        "rheology.nu",
        "= 0 is the local rheology, which cannot take a dirichlet wall value; use \"local\" or \"neumann\"");
  }
  return s;
}

namespace {
/// P(z) of the shear cell with the z-independent parts of F computed once (two erfc per point).
struct ShearCellPressure {
  explicit ShearCellPressure(const ShearCellParams& c)
      : P_w(c.P_w), dP(c.P_b - c.P_w), zc((c.H + c.Delta) / 2), L(c.half_width()) {
    offset = -Phi(zc - L) + Phi(-L - zc);
    F0 = F(0);
  }
  // docs/physics.md#pressure-profile: F(z) = Phi(z+z_c) - Phi(z_c-L) - Phi(z-z_c) + Phi(-L-z_c), d = 1,
  // the hydrostatic integral of the two Gaussian buffer forces centred at +-z_c.
  static double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
  double F(double z) const { return Phi(z + zc) - Phi(z - zc) + offset; }
  double operator()(double z) const { return P_w + dP * F(z) / F0; }
  double P_w, dP, zc, L, offset = 0, F0 = 1;
};
}  // namespace

double shear_cell_pressure(const ShearCellParams& c, double z) {
  if (c.tabulated_pressure()) return interpolate_table(c.pressure_z, c.pressure_P, z);
  return ShearCellPressure(c)(z);
}

StressField1D build_stress_field(const Scene& s) {
  StressField1D f;
  const int n = s.n;
  const double mu_c = critical_friction(s.rheology.law);
  double z0 = 0, z1 = 0;
  switch (s.geometry) {
    case Geometry::ShearCell: z0 = -s.cell.half_width(), z1 = s.cell.half_width(); break;
    case Geometry::Slab: z1 = s.slab.L; break;
    case Geometry::Incline: z1 = s.incline.h; break;
    case Geometry::Annulus: z0 = s.annulus.R_i, z1 = s.annulus.R_o; break;
    case Geometry::Chute: z0 = -s.chute.W / 2, z1 = s.chute.W / 2; break;
    case Geometry::PlanarGravity: z1 = s.gravity.L; break;
  }
  const bool symmetric = s.geometry == Geometry::ShearCell || s.geometry == Geometry::Chute;
  f.h = (z1 - z0) / (n - 1);
  f.z.resize(n), f.P.resize(n), f.Y.resize(n), f.mu_a.resize(n), f.sign.assign(n, 1.0);
  for (int i = 0; i < n; ++i)  // from both ends, so a symmetric grid is symmetric to the last bit
    f.z[i] = (i <= (n - 1) / 2) ? z0 + i * f.h : z1 - (n - 1 - i) * f.h;
  if (symmetric && n % 2 == 1) f.z[(n - 1) / 2] = 0.0;

  const ShearCellPressure cell_pressure(s.cell);
  for (int i = 0; i < n; ++i) {
    const double z = f.z[i];
    double P = 1, mu = 0;
    switch (s.geometry) {
      case Geometry::ShearCell:
        f.tau = s.cell.Y_b * mu_c * s.cell.P_b;
        P = s.cell.tabulated_pressure() ? interpolate_table(s.cell.pressure_z, s.cell.pressure_P, z)
                                        : cell_pressure(z);
        mu = f.tau / P;
        break;
      case Geometry::Slab:
        f.tau = s.slab.Y * mu_c * s.slab.P;
        P = s.slab.P, mu = f.tau / P;
        break;
      case Geometry::Incline: {
        // Free surface at z = h: P = phi rho g cos(theta) (h - z) with rho = g = d = 1; the
        // stress ratio is tan(theta) at every depth.
        const double th = s.incline.theta * M_PI / 180;
        P = s.incline.phi * std::cos(th) * (s.incline.h - z), mu = std::tan(th);
        f.tau = mu * s.incline.phi * std::cos(th) * s.incline.h;  // at the base
        f.origin = VelocityOrigin::FixedBottom;
        break;
      }
      case Geometry::Annulus: {
        // Torque balance: tau r^2 = const; tau at R_i is Y_i mu_c P.
        f.tau = s.annulus.Y_i * mu_c * s.annulus.P;
        const double q = s.annulus.R_i / z;
        P = s.annulus.P, mu = f.tau * q * q / P;
        f.origin = VelocityOrigin::FixedOuter;
        break;
      }
      case Geometry::Chute: {
        // Weight balanced by the walls: tau linear across the gap, zero in the middle; the flow
        // is downward, so u peaks at the centre: du/dz = -sign(z) gamma_dot.
        f.tau = s.chute.Y_w * mu_c * s.chute.P;
        P = s.chute.P, mu = f.tau * std::fabs(2 * z / s.chute.W) / P;
        f.sign[i] = z > 0 ? -1.0 : 1.0;
        f.origin = VelocityOrigin::FixedBottom;
        break;
      }
      case Geometry::PlanarGravity:
        f.tau = s.gravity.Y_top * mu_c * s.gravity.P_top;
        P = s.gravity.P_top + s.gravity.phi_g * (s.gravity.L - z), mu = f.tau / P;
        f.origin = VelocityOrigin::FixedBottom;
        break;
    }
    f.P[i] = P;
    f.mu_a[i] = mu;
    f.Y[i] = mu / mu_c;
  }
  if (s.geometry == Geometry::Annulus) f.r = f.z;
  return f;
}

}  // namespace nlrheo
