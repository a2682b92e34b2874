#include "nlrheo/scene/scene.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/scene/param_reader.hpp"

namespace nlrheo {

const char* to_string(BoundaryType t) {
  switch (t) {
    case BoundaryType::Dirichlet: return "dirichlet";
    case BoundaryType::Local: return "local";
    case BoundaryType::Neumann: return "neumann";
  }
  return "?";
}
const char* to_string(Scheme s) { return s == Scheme::Compact4 ? "compact4" : "second_order"; }
const char* to_string(Geometry g) { return g == Geometry::ShearCell ? "shear_cell" : "slab"; }

namespace {

BoundaryCondition read_boundary(ParamReader& p, const std::string& side) {
  const std::string prefix = "boundary." + side;
  BoundaryCondition bc;
  const std::string type = p.get_choice(prefix + ".type", {"dirichlet", "local", "neumann"}, std::string("local"));
  if (type == "dirichlet") {
    bc.type = BoundaryType::Dirichlet;
    bc.I = p.get_double(prefix + ".I");
    // The log formulation s = ln I needs I > 0 on every Dirichlet side.
    if (!(bc.I > 0)) p.fail(prefix + ".I", "must be > 0 (the solver works with ln I)");
  } else if (type == "local") {
    bc.type = BoundaryType::Local;
  } else {
    bc.type = BoundaryType::Neumann;
  }
  return bc;
}

}  // namespace

Scene read_scene(ParamReader& p) {
  Scene s;
  const std::string geometry = p.get_choice("scene.geometry", {"shear_cell", "slab"}, std::string("shear_cell"));
  s.geometry = geometry == "slab" ? Geometry::Slab : Geometry::ShearCell;
  s.rheology = read_rheology(p);
  const double mu_c = critical_friction(s.rheology.law);
  const double mu_max = max_friction(s.rheology.law);

  if (s.geometry == Geometry::ShearCell) {
    auto& c = s.cell;
    c.H = p.positive("cell.H", p.get_double("cell.H", c.H));
    c.Delta = p.non_negative("cell.Delta", p.get_double("cell.Delta", c.Delta));
    c.Y_b = p.positive("cell.Y_b", p.get_double("cell.Y_b"));
    c.P_b = p.positive("cell.P_b", p.get_double("cell.P_b", c.P_b));
    c.P_w = p.positive("cell.P_w", p.get_double("cell.P_w"));
    if (c.P_w > c.P_b) p.fail("cell.P_w", fmt::format("must be <= cell.P_b = {} (the buffers raise P towards the bulk)", c.P_b));
    if (c.Y_b * mu_c * c.P_b / c.P_w >= mu_max)
      p.fail("cell.Y_b", fmt::format("stress ratio at the walls {:.6g} reaches mu_2 = {}: no steady flow",
                                     c.Y_b * mu_c * c.P_b / c.P_w, mu_max));
  } else {
    auto& sl = s.slab;
    sl.L = p.positive("slab.L", p.get_double("slab.L", sl.L));
    sl.Y = p.positive("slab.Y", p.get_double("slab.Y"));
    sl.P = p.positive("slab.P", p.get_double("slab.P", sl.P));
    if (sl.Y * mu_c >= mu_max)
      p.fail("slab.Y", fmt::format("stress ratio {:.6g} reaches mu_2 = {}: no steady flow", sl.Y * mu_c, mu_max));
  }

  s.bottom = read_boundary(p, "bottom");
  s.top = read_boundary(p, "top");

  const long long n = p.get_int("grid.n", s.n);
  if (n < 3) p.fail("grid.n", "must be >= 3");
  if (n > 100'000'000) p.fail("grid.n", "must be <= 1e8");
  s.n = static_cast<int>(n);

  auto& o = s.solver;
  o.scheme = p.get_choice("solver.scheme", {"compact4", "second_order"}, std::string("compact4")) == "compact4"
                 ? Scheme::Compact4 : Scheme::SecondOrder;
  o.tolerance = p.positive("solver.tolerance", p.get_double("solver.tolerance", o.tolerance));
  const long long it = p.get_int("solver.max_iterations", o.max_iterations);
  if (it < 1 || it > 10000) p.fail("solver.max_iterations", "must be in [1, 10000]");
  o.max_iterations = static_cast<int>(it);
  const std::string pt = p.get_choice("solver.pseudo_time", {"auto", "always", "never"}, std::string("auto"));
  o.pseudo_time = pt == "always" ? PseudoTimeMode::Always : pt == "never" ? PseudoTimeMode::Never : PseudoTimeMode::Auto;
  o.verbose = p.get_bool("solver.verbose", false);

  // A "local" wall needs flow there: I_loc(Y_wall) > 0.
  const StressField1D f = build_stress_field(s);
  auto check_local = [&](const BoundaryCondition& bc, const std::string& side, double Y) {
    if (bc.type == BoundaryType::Local && !(Y > 1))
      p.fail("boundary." + side + ".type",
             fmt::format("\"local\" needs Y > 1 at the wall, where Y = {:.6g} (I_loc = 0); use \"neumann\" or \"dirichlet\"", Y));
  };
  check_local(s.bottom, "bottom", f.Y.front());
  check_local(s.top, "top", f.Y.back());
  if (s.rheology.nu == 0 && (s.bottom.type == BoundaryType::Dirichlet || s.top.type == BoundaryType::Dirichlet)) {
    // The local rheology is algebraic: a Dirichlet value could not be honoured.
    p.fail("rheology.nu", "= 0 is the local rheology, which cannot take a dirichlet wall value; use \"local\" or \"neumann\"");
  }
  return s;
}

double shear_cell_pressure(const ShearCellParams& c, double z) {
  // PHYSICS.md: F(z) = Phi(z+z_c) - Phi(z_c-L) - Phi(z-z_c) + Phi(-L-z_c), d = 1,
  // the hydrostatic integral of the two Gaussian buffer forces centred at +-z_c.
  const double zc = (c.H + c.Delta) / 2, L = c.half_width();
  auto Phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  auto F = [&](double x) { return Phi(x + zc) - Phi(zc - L) - Phi(x - zc) + Phi(-L - zc); };
  return c.P_w + (c.P_b - c.P_w) * F(z) / F(0);
}

StressField1D build_stress_field(const Scene& s) {
  StressField1D f;
  const int n = s.n;
  const double mu_c = critical_friction(s.rheology.law);
  double z0, z1;
  if (s.geometry == Geometry::ShearCell) {
    z0 = -s.cell.half_width();
    z1 = s.cell.half_width();
    f.tau = s.cell.Y_b * mu_c * s.cell.P_b;
  } else {
    z0 = 0;
    z1 = s.slab.L;
    f.tau = s.slab.Y * mu_c * s.slab.P;
  }
  f.h = (z1 - z0) / (n - 1);
  f.z.resize(n), f.P.resize(n), f.Y.resize(n), f.mu_a.resize(n);
  for (int i = 0; i < n; ++i) {
    // z from both ends so that a symmetric grid is symmetric to the last bit.
    f.z[i] = (i <= (n - 1) / 2) ? z0 + i * f.h : z1 - (n - 1 - i) * f.h;
    f.P[i] = s.geometry == Geometry::ShearCell ? shear_cell_pressure(s.cell, f.z[i]) : s.slab.P;
    f.mu_a[i] = f.tau / f.P[i];
    f.Y[i] = f.mu_a[i] / mu_c;
  }
  if (s.geometry == Geometry::ShearCell && n % 2 == 1) f.z[(n - 1) / 2] = 0.0;
  return f;
}

}  // namespace nlrheo
