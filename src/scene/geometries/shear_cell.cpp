#include "nlrheo/scene/geometries/shear_cell.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo {
namespace {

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

void ShearCellParams::read(GeometryReader& r) {
  ParamReader& p = r.params();
  const double mu_c = r.mu_c();
  H = r.length("H", H);
  Delta = r.length("Delta", Delta, /*allow_zero=*/true);
  if (p.has("cell.pressure_profile")) {
    // Measured P(z): P_b (the stress scale, tau = Y_b mu_c P_b) defaults to the table at z = 0.
    read_pressure_profile(p, *this);
    if (p.has("cell.P_w"))
      r.fail("P_w", "not used with cell.pressure_profile (the table gives P at the walls)");
    P_b = r.scale("P_b", interpolate_table(pressure_z, pressure_P, 0.0));
    P_w = std::min(pressure_P.front(), pressure_P.back());
    r.stress_or_velocity("Y_b", "U_w", Y_b);
    const double P_min = *std::min_element(pressure_P.begin(), pressure_P.end());
    if (!r.velocity_control()) r.below_mu_max("Y_b", Y_b * mu_c * P_b / P_min);
    return;
  }
  P_b = r.scale("P_b", P_b);
  P_w = r.scale("P_w");
  r.stress_or_velocity("Y_b", "U_w", Y_b);
  if (P_w > P_b)
    r.fail("P_w", fmt::format("must be <= cell.P_b = {} (the buffers raise P towards the bulk)", P_b));
  if (!r.velocity_control()) r.below_mu_max("Y_b", Y_b * mu_c * P_b / P_w);
}

void ShearCellParams::fill(StressField1D& f, double mu_c) const {
  f.tau = Y_b * mu_c * P_b;
  const ShearCellPressure analytic(*this);
  for (std::size_t i = 0; i < f.z.size(); ++i) {
    const double z = f.z[i];
    f.P[i] = tabulated_pressure() ? interpolate_table(pressure_z, pressure_P, z) : analytic(z);
    f.mu_a[i] = f.tau / f.P[i];
  }
}

double shear_cell_pressure(const ShearCellParams& c, double z) {
  if (c.tabulated_pressure()) return interpolate_table(c.pressure_z, c.pressure_P, z);
  return ShearCellPressure(c)(z);
}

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

}  // namespace nlrheo
