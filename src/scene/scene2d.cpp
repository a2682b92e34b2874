#include "nlrheo/scene/scene2d.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/memory.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/value_ranges.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo {

const char* to_string(Boundary2DType t) {
  switch (t) {
    case Boundary2DType::Dirichlet: return "dirichlet";
    case Boundary2DType::Local: return "local";
    case Boundary2DType::Neumann: return "neumann";
    case Boundary2DType::Periodic: return "periodic";
  }
  return "?";
}
const char* to_string(Side s) {
  static const char* names[] = {"left", "right", "bottom", "top"};
  return names[static_cast<int>(s)];
}
const char* to_string(Preconditioner p) {
  switch (p) {
    case Preconditioner::Auto: return "auto";
    case Preconditioner::GAMG: return "gamg";
    case Preconditioner::MG: return "mg";
    case Preconditioner::Hypre: return "hypre";
    case Preconditioner::ILU: return "ilu";
    case Preconditioner::LU: return "lu";
  }
  return "?";
}

// Expression2D: expression2d.cpp (muparser, opened at run time).

namespace {

/// A key that takes a number or an expression string; numbers become their exact text.
std::string read_expression(ParamReader& p, const std::string& key, const char* fallback = nullptr) {
  if (!p.has(key)) {
    if (fallback == nullptr) p.fail(key, "required key is missing (a number or an expression in x, z)");
    return p.get_string(key, fallback);
  }
  try {
    return fmt::format("{:.17g}", p.get_double(key));
  } catch (const InputError&) {
    return p.get_string(key);  // not a number: must be a string (or the error says so)
  }
}

/// The stress field read from a CSV grid: columns x, z and the named values, bilinear.
class GridFile {
 public:
  GridFile(ParamReader& p, const std::string& key, const std::filesystem::path& path)
      : key_(key), path_(path) {
    table_ = io::read_csv(path);
    auto col = [&](const std::string& name) -> const std::vector<double>* {
      for (std::size_t k = 0; k < table_.names.size(); ++k)
        if (table_.names[k] == name) return &table_.columns[k];
      return nullptr;
    };
    const auto* xs = col("x");
    const auto* zs = col("z");
    if (!xs || !zs) p.fail(key, "the file needs columns x and z");
    ux_ = unique_sorted(*xs);
    uz_ = unique_sorted(*zs);
    if (ux_.size() < 2 || uz_.size() < 2 || ux_.size() * uz_.size() != xs->size())
      p.fail(key, fmt::format("the file's {} rows must form a rectilinear grid (found {} x and {} z values)",
                              xs->size(), ux_.size(), uz_.size()));
    slot_.assign(xs->size(), std::numeric_limits<std::size_t>::max());
    for (std::size_t r = 0; r < xs->size(); ++r) {
      const std::size_t i = locate_exact(ux_, (*xs)[r]), j = locate_exact(uz_, (*zs)[r]);
      std::size_t& s = slot_[j * ux_.size() + i];
      if (s != std::numeric_limits<std::size_t>::max())
        p.fail(key, fmt::format("the file has (x, z) = ({}, {}) twice", (*xs)[r], (*zs)[r]));
      s = r;
    }
  }
  bool has(const std::string& name) const {
    return std::find(table_.names.begin(), table_.names.end(), name) != table_.names.end();
  }
  /// Bilinear value of column `name` at (x, z); InputError outside the file's rectangle.
  double at(const std::string& name, double x, double z) const {
    const auto k = static_cast<std::size_t>(std::find(table_.names.begin(), table_.names.end(), name) -
                                            table_.names.begin());
    const auto& c = table_.columns[k];
    auto [i, tx] = bracket(ux_, x, "x");
    auto [j, tz] = bracket(uz_, z, "z");
    auto v = [&](std::size_t a, std::size_t b) { return c[slot_[b * ux_.size() + a]]; };
    return (1 - tz) * ((1 - tx) * v(i, j) + tx * v(i + 1, j)) +
           tz * ((1 - tx) * v(i, j + 1) + tx * v(i + 1, j + 1));
  }

 private:
  static std::vector<double> unique_sorted(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  }
  static std::size_t locate_exact(const std::vector<double>& u, double v) {
    return static_cast<std::size_t>(std::lower_bound(u.begin(), u.end(), v) - u.begin());
  }
  std::pair<std::size_t, double> bracket(const std::vector<double>& u, double v, const char* axis) const {
    const double span = u.back() - u.front(), slack = 1e-9 * span;
    if (v < u.front() - slack || v > u.back() + slack)
      throw InputError(fmt::format("{} = \"{}\": grid node {} = {} lies outside the file's range [{}, {}]",
                                   key_, path_.string(), axis, v, u.front(), u.back()));
    v = std::clamp(v, u.front(), u.back());
    std::size_t i = static_cast<std::size_t>(std::upper_bound(u.begin(), u.end(), v) - u.begin());
    i = std::clamp<std::size_t>(i, 1, u.size() - 1) - 1;
    return {i, (v - u[i]) / (u[i + 1] - u[i])};
  }
  std::string key_;
  std::filesystem::path path_;
  io::CsvTable table_;
  std::vector<double> ux_, uz_;
  std::vector<std::size_t> slot_;  // grid slot -> row
};

Boundary2D read_side(ParamReader& p, Side side) {
  const std::string prefix = fmt::format("boundary.{}", to_string(side));
  Boundary2D b;
  const std::string type =
      p.get_choice(prefix + ".type", {"dirichlet", "local", "neumann", "periodic"}, std::string("neumann"));
  if (type == "dirichlet") {
    b.type = Boundary2DType::Dirichlet;
    b.I_expression = read_expression(p, prefix + ".I");
  } else if (type == "local") {
    b.type = Boundary2DType::Local;
  } else if (type == "neumann") {
    b.type = Boundary2DType::Neumann;
  } else {
    b.type = Boundary2DType::Periodic;
  }
  return b;
}

}  // namespace

Scene2D read_scene2d(ParamReader& p) {
  Scene2D s;
  s.rheology = read_rheology(p);
  const double mu_c = critical_friction(s.rheology.law);
  const double mu_max = max_friction(s.rheology.law);
  auto& f = s.field;
  f.L_x = p.get("field2d.L_x", rules::positive, ranges::kLength);
  f.L_z = p.get("field2d.L_z", rules::positive, ranges::kLength);
  for (Side side : {Side::Left, Side::Right, Side::Bottom, Side::Top})
    s.sides[static_cast<int>(side)] = read_side(p, side);

  auto pair_periodic = [&](Side a, Side b) {
    const bool pa = s.side(a).type == Boundary2DType::Periodic,
               pb = s.side(b).type == Boundary2DType::Periodic;
    if (pa != pb)
      p.fail(fmt::format("boundary.{}.type", to_string(pa ? b : a)),
             fmt::format("must be \"periodic\" too: boundary.{} is periodic (periodic sides come in pairs)",
                         to_string(pa ? a : b)));
    return pa;
  };
  f.periodic_x = pair_periodic(Side::Left, Side::Right);
  f.periodic_z = pair_periodic(Side::Bottom, Side::Top);

  auto read_n = [&](const char* key) {
    const long long n = p.get_int(key);
    if (n < 3) p.fail(key, "must be >= 3");
    if (n > 32768) p.fail(key, "must be <= 32768");
    return static_cast<int>(n);
  };
  f.n_x = read_n("grid.n_x");
  f.n_z = read_n("grid.n_z");
  if (static_cast<double>(f.n_x) * f.n_z > 2.0e9)
    p.fail("grid.n_x", "n_x * n_z must stay below 2^31 (PETSc indices)");
  // Before any field of n_x n_z nodes is allocated (docs/numerics.md: 650-800 bytes per node
  // measured at one rank, multigrid included).
  if (const std::string why =
          memory_shortfall((64ull << 20) + 1000ull * f.n_x * f.n_z, "1000 bytes per node");
      !why.empty())
    p.fail("grid.n_x", why);
  f.h_x = f.L_x / (f.periodic_x ? f.n_x : f.n_x - 1);
  f.h_z = f.L_z / (f.periodic_z ? f.n_z : f.n_z - 1);
  f.x.resize(f.n_x), f.z.resize(f.n_z);
  for (int i = 0; i < f.n_x; ++i) f.x[i] = i * f.h_x;
  for (int j = 0; j < f.n_z; ++j) f.z[j] = j * f.h_z;
  if (!f.periodic_x) f.x.back() = f.L_x;
  if (!f.periodic_z) f.z.back() = f.L_z;

  // ---- the stress field -------------------------------------------------------------------
  const bool has_tau = p.has("field2d.tau"), has_mu = p.has("field2d.mu_a"), has_file = p.has("field2d.file");
  if (has_tau + has_mu + has_file != 1)
    p.fail(has_file ? "field2d.file"
           : has_mu ? "field2d.mu_a"
                    : "field2d.tau",
           "give exactly one of field2d.tau (with P), field2d.mu_a or field2d.file");
  const std::size_t N = f.size();
  f.P.resize(N), f.mu_a.resize(N), f.Y.resize(N);
  std::string stress_key;
  if (has_file) {
    stress_key = "field2d.file";
    std::filesystem::path path = p.get_string(stress_key);
    const std::filesystem::path scene_path = p.source_name();
    if (path.is_relative() && std::filesystem::is_regular_file(scene_path))
      path = scene_path.parent_path() / path;
    s.stress_source = "file:" + path.string();
    GridFile g(p, stress_key, path);
    const bool mu_form = g.has("mu_a");
    if (!mu_form && !(g.has("tau") && g.has("P")))
      p.fail(stress_key, "the file needs a column mu_a, or columns tau and P");
    for (int j = 0; j < f.n_z; ++j)
      for (int i = 0; i < f.n_x; ++i) {
        const std::size_t k = f.index(i, j);
        f.P[k] = g.has("P") ? g.at("P", f.x[i], f.z[j]) : 1.0;
        f.mu_a[k] = mu_form ? g.at("mu_a", f.x[i], f.z[j]) : g.at("tau", f.x[i], f.z[j]) / f.P[k];
      }
  } else {
    const bool tau_form = has_tau;
    stress_key = tau_form ? "field2d.tau" : "field2d.mu_a";
    s.stress_source = tau_form ? "tau/P" : "mu_a";
    const Expression2D main(read_expression(p, stress_key), stress_key, f.L_x, f.L_z, mu_c);
    const Expression2D pressure(read_expression(p, "field2d.P", tau_form ? nullptr : "1"), "field2d.P", f.L_x,
                                f.L_z, mu_c);
    for (int j = 0; j < f.n_z; ++j)
      for (int i = 0; i < f.n_x; ++i) {
        const std::size_t k = f.index(i, j);
        f.P[k] = pressure(f.x[i], f.z[j]);
        const double v = main(f.x[i], f.z[j]);
        f.mu_a[k] = tau_form ? v / f.P[k] : v;
      }
  }
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const std::size_t k = f.index(i, j);
      if (!(f.P[k] > 0) || !std::isfinite(f.P[k]))
        p.fail(has_file ? stress_key : "field2d.P",
               fmt::format("P = {} at (x, z) = ({}, {}): must be > 0", f.P[k], f.x[i], f.z[j]));
      if (!(f.mu_a[k] >= 0) || !std::isfinite(f.mu_a[k]))
        p.fail(stress_key,
               fmt::format("tau/P = {} at (x, z) = ({}, {}): must be finite and >= 0 (tau is the magnitude "
                           "of the shear stress)",
                           f.mu_a[k], f.x[i], f.z[j]));
      if (f.mu_a[k] >= mu_max)
        p.fail(stress_key,
               fmt::format("tau/P = {:.6g} at (x, z) = ({}, {}) reaches mu_2 = {}: no steady flow", f.mu_a[k],
                           f.x[i], f.z[j], mu_max));
      f.Y[k] = f.mu_a[k] / mu_c;
    }

  // ---- anti-plane velocity --------------------------------------------------------------
  s.antiplane = p.get_choice("field2d.velocity", {"none", "antiplane"}, std::string("none")) == "antiplane";
  if (s.antiplane) {
    const Expression2D dir(read_expression(p, "field2d.direction", "pi/2"), "field2d.direction", f.L_x, f.L_z,
                           mu_c);
    f.direction.resize(N);
    for (int j = 0; j < f.n_z; ++j)
      for (int i = 0; i < f.n_x; ++i) f.direction[f.index(i, j)] = dir(f.x[i], f.z[j]);
  }

  // ---- boundary values --------------------------------------------------------------------
  // A fixed side owns its nodes; at a corner of two fixed sides the bottom/top side wins.
  f.s_fixed.assign(N, std::numeric_limits<double>::quiet_NaN());
  for (Side side : {Side::Left, Side::Right, Side::Bottom, Side::Top}) {
    const Boundary2D& b = s.side(side);
    if (b.type != Boundary2DType::Dirichlet && b.type != Boundary2DType::Local) continue;
    const std::string key =
        fmt::format("boundary.{}.{}", to_string(side), b.type == Boundary2DType::Dirichlet ? "I" : "type");
    std::unique_ptr<Expression2D> expr;
    if (b.type == Boundary2DType::Dirichlet)
      expr = std::make_unique<Expression2D>(b.I_expression, key, f.L_x, f.L_z, mu_c);
    const bool vertical = side == Side::Left || side == Side::Right;
    const int count = vertical ? f.n_z : f.n_x;
    for (int m = 0; m < count; ++m) {
      const int i = vertical ? (side == Side::Left ? 0 : f.n_x - 1) : m;
      const int j = vertical ? m : (side == Side::Bottom ? 0 : f.n_z - 1);
      const std::size_t k = f.index(i, j);
      double I;
      if (expr) {
        I = (*expr)(f.x[i], f.z[j]);
        if (!(I > 0) || !std::isfinite(I))
          p.fail(key, fmt::format("I = {} at (x, z) = ({}, {}): must be > 0 (the solver works with ln I)", I,
                                  f.x[i], f.z[j]));
      } else {
        I = I_loc_of(s.rheology.law, f.mu_a[k]);
        if (!(I > 0))
          p.fail(key,
                 fmt::format(
                     "\"local\" needs Y > 1 on the side, where Y = {:.6g} at (x, z) = ({}, {}) (I_loc = 0); "
                     "use \"neumann\" or \"dirichlet\"",
                     f.Y[k], f.x[i], f.z[j]));
      }
      f.s_fixed[k] = std::log(I);
    }
  }
  if (s.rheology.nu == 0) {
    for (Side side : {Side::Left, Side::Right, Side::Bottom, Side::Top})
      if (s.side(side).type == Boundary2DType::Dirichlet)
        p.fail("rheology.nu",
               "= 0 is the local rheology, which cannot take a dirichlet side value; use \"local\" or "
               "\"neumann\"");
  }

  // ---- solver -------------------------------------------------------------------------------
  auto& o = s.solver;
  o.tolerance = p.get("solver.tolerance", o.tolerance, rules::positive);
  const long long it = p.get_int("solver.max_iterations", o.max_iterations);
  if (it < 1 || it > 10000) p.fail("solver.max_iterations", "must be in [1, 10000]");
  o.max_iterations = static_cast<int>(it);
  const std::string pt = p.get_choice("solver.pseudo_time", {"auto", "always", "never"}, std::string("auto"));
  o.pseudo_time = pt == "always"  ? Solver2DOptions::PseudoTime::Always
                  : pt == "never" ? Solver2DOptions::PseudoTime::Never
                                  : Solver2DOptions::PseudoTime::Auto;
  const std::string pc = p.get_choice("solver.preconditioner", {"auto", "mg", "hypre", "gamg", "ilu", "lu"},
                                      std::string("auto"));
  o.preconditioner = pc == "mg"      ? Preconditioner::MG
                     : pc == "hypre" ? Preconditioner::Hypre
                     : pc == "gamg"  ? Preconditioner::GAMG
                     : pc == "ilu"   ? Preconditioner::ILU
                     : pc == "lu"    ? Preconditioner::LU
                                     : Preconditioner::Auto;
  o.ksp_rtol = p.get_double("solver.ksp_rtol", o.ksp_rtol);
  if (!(o.ksp_rtol > 0 && o.ksp_rtol < 1)) p.fail("solver.ksp_rtol", "must be in (0, 1)");
  o.grid_sequence = p.get_bool("solver.grid_sequence", o.grid_sequence);
  o.certifying_step = p.get_bool("solver.certifying_step", o.certifying_step);
  const std::string co =
      p.get_choice("solver.coarse_operators", {"auto", "galerkin", "rediscretised"}, std::string("auto"));
  o.coarse_operators = co == "galerkin"        ? Solver2DOptions::CoarseOperators::Galerkin
                       : co == "rediscretised" ? Solver2DOptions::CoarseOperators::Rediscretised
                                               : Solver2DOptions::CoarseOperators::Auto;
  o.verbose = p.get_bool("solver.verbose", false);
  return s;
}

}  // namespace nlrheo
