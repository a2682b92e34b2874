#include "nlrheo/scene/scene.hpp"

#include <cmath>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/memory.hpp"
#include "nlrheo/core/param_reader.hpp"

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
const char* to_string(const GeometryParams& g) {
  return std::visit([](const auto& geometry) { return std::decay_t<decltype(geometry)>::kTraits.name; }, g);
}

std::string stress_parameter_key(const GeometryParams& g) {
  return std::visit(
      [](const auto& geometry) {
        using G = std::decay_t<decltype(geometry)>;
        return std::string(G::kTraits.table) + "." + G::kTraits.stress_key;
      },
      g);
}

double& stress_parameter(Scene& s) {
  return std::visit([](auto& geometry) -> double& { return geometry.stress_parameter(); }, s.geometry);
}
double stress_parameter(const Scene& s) { return stress_parameter(const_cast<Scene&>(s)); }

double bulk_Y(const Scene& s) {
  const double mu_c = critical_friction(s.rheology.law);
  return std::visit([&](const auto& geometry) { return geometry.bulk_Y(mu_c); }, s.geometry);
}

namespace {

BoundaryCondition read_boundary(ParamReader& p, const std::string& side, const std::string& fallback,
                                bool ngf) {
  const std::string prefix = "boundary." + side;
  BoundaryCondition bc;
  const std::string type = p.get_choice(prefix + ".type", {"dirichlet", "local", "neumann"}, fallback);
  // The Dirichlet value is I for the gradient model and the fluidity g for NGF: the other key is refused.
  if (ngf && p.has(prefix + ".I"))
    p.fail(prefix + ".I",
           "is a gradient-model wall value; under rheology.model = \"ngf\" give the fluidity g");
  if (!ngf && p.has(prefix + ".g"))
    p.fail(prefix + ".g", "is an NGF wall value (fluidity); needs rheology.model = \"ngf\"");
  if (type == "dirichlet" && ngf) {
    bc.type = BoundaryType::Dirichlet;
    bc.g = fallback == "dirichlet" ? p.get(prefix + ".g", 0.0, rules::non_negative)
                                   : p.get(prefix + ".g", rules::non_negative);
  } else if (type == "dirichlet") {
    bc.type = BoundaryType::Dirichlet;
    // I = 0 is a no-flow wall (the incline's rough base is the default one).
    bc.I = fallback == "dirichlet" ? p.get(prefix + ".I", 0.0, rules::non_negative)
                                   : p.get(prefix + ".I", rules::non_negative);
  } else if (type == "local") {
    bc.type = BoundaryType::Local;
    bc.factor = p.get(prefix + ".factor", 1.0, rules::positive);
  } else {
    bc.type = BoundaryType::Neumann;
  }
  return bc;
}

// The geometry named by [scene] geometry, default-constructed (the first alternative is the default).
template <std::size_t K = 0>
GeometryParams geometry_named(const std::string& name) {
  if constexpr (K < std::variant_size_v<GeometryParams>) {
    using G = std::variant_alternative_t<K, GeometryParams>;
    return name == G::kTraits.name ? GeometryParams(G{}) : geometry_named<K + 1>(name);
  } else {
    return GeometryParams{};
  }
}

template <std::size_t... K>
std::vector<std::string_view> geometry_names(std::index_sequence<K...>) {
  return {std::variant_alternative_t<K, GeometryParams>::kTraits.name...};
}

}  // namespace

Scene read_scene(ParamReader& p) {
  Scene s;
  static const std::vector<std::string_view> names =
      geometry_names(std::make_index_sequence<std::variant_size_v<GeometryParams>>{});
  const std::string geometry = p.get_choice("scene.geometry", names, std::string(names.front()));
  s.geometry = geometry_named(geometry);
  s.rheology = read_rheology(p);
  const double mu_c = critical_friction(s.rheology.law);
  const double mu_max = max_friction(s.rheology.law);

  // The geometry's own keys, then the walls with the defaults a user of it expects (rough
  // no-flow base and free surface on an incline, a driven inner and free outer side in the
  // annulus, ...).
  bool polar = false;
  const char* velocity_key = nullptr;
  std::visit(
      [&](auto& g) {
        using G = std::decay_t<decltype(g)>;
        GeometryReader reader(p, G::kTraits.table, mu_c, mu_max, s.U_target);
        g.read(reader);
        s.bottom = read_boundary(p, "bottom", G::kTraits.bottom_wall, s.rheology.is_ngf());
        s.top = read_boundary(p, "top", G::kTraits.top_wall, s.rheology.is_ngf());
        polar = G::kTraits.polar;
        velocity_key = G::kTraits.velocity_key;
      },
      s.geometry);

  const long long n = p.get_int("grid.n", s.n);
  if (n < 3) p.fail("grid.n", "must be >= 3");
  if (n > 100'000'000) p.fail("grid.n", "must be <= 1e8");
  // Before anything of n nodes is allocated (the stress field below, the solve): a grid beyond
  // the memory is bad input, not a std::bad_alloc later.
  if (const std::string why =
          memory_shortfall(solve1d_bytes(n), fmt::format("{} bytes per node", kSolve1DBytesPerNode));
      !why.empty())
    p.fail("grid.n", why);
  s.n = static_cast<int>(n);

  auto& o = s.solver;
  // Numerov's compact scheme is for I'' = F(z, I); the polar Laplacian has a first-derivative
  // term, so the annulus is second order.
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
  o.tolerance = p.get("solver.tolerance", o.tolerance, rules::positive);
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
  if (s.U_target && velocity_key == nullptr)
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

StressField1D build_stress_field(const Scene& s) {
  StressField1D f;
  const int n = s.n;
  const double mu_c = critical_friction(s.rheology.law);
  std::visit(
      [&](const auto& g) {
        using G = std::decay_t<decltype(g)>;
        const auto [z0, z1] = g.span();
        f.h = (z1 - z0) / (n - 1);
        f.z.resize(n), f.P.resize(n), f.Y.resize(n), f.mu_a.resize(n), f.sign.assign(n, 1.0);
        for (int i = 0; i < n; ++i)  // from both ends, so a symmetric grid is symmetric to the last bit
          f.z[i] = (i <= (n - 1) / 2) ? z0 + i * f.h : z1 - (n - 1 - i) * f.h;
        if (G::kTraits.symmetric && n % 2 == 1) f.z[(n - 1) / 2] = 0.0;
        g.fill(f, mu_c);
      },
      s.geometry);
  for (int i = 0; i < n; ++i) f.Y[i] = f.mu_a[i] / mu_c;
  return f;
}

}  // namespace nlrheo
