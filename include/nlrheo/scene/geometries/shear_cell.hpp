#pragma once
/// [cell]: the paper's shear cell, z in [-H/2 - Delta, H/2 + Delta]: the bulk |z| < H/2 at
/// pressure P_b, buffers of width Delta next to walls at P_w (docs/physics.md#pressure-profile).
/// A tabulated pressure (pressure_z non-empty) replaces the analytic P(z): linear interpolation,
/// constant beyond the ends; P_w is then unused.
#include <string>
#include <vector>

#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct ShearCellParams {
  static constexpr GeometryTraits kTraits{.name = "shear_cell",
                                          .table = "cell",
                                          .stress_key = "Y_b",
                                          .velocity_key = "U_w",
                                          .bottom_wall = "local",
                                          .top_wall = "local",
                                          .symmetric = true};

  double H = 45, Delta = 5, Y_b = 0.9, P_b = 1, P_w = 0.6;
  std::vector<double> pressure_z, pressure_P;          ///< measured P(z) (z from the centre, increasing)
  double half_width() const { return H / 2 + Delta; }  ///< L: walls at z = +-L
  bool tabulated_pressure() const { return !pressure_z.empty(); }

  double& stress_parameter() { return Y_b; }
  double bulk_Y(double /*mu_c*/) const { return Y_b; }
  void read(GeometryReader& r);
  Span span() const { return {-half_width(), half_width()}; }
  void fill(StressField1D& f, double mu_c) const;
};

/// Shear-cell pressure profile (exposed for tests and for the DEM comparison): the table when
/// c.pressure_z is set, else the analytic profile.
double shear_cell_pressure(const ShearCellParams& c, double z);
/// Linear interpolation in a table (z strictly increasing), constant beyond the ends.
double interpolate_table(const std::vector<double>& z, const std::vector<double>& v, double x);
/// Checks a pressure table for the shear cell of half-width L: >= 2 rows, finite, z strictly
/// increasing and inside [-L, L], P > 0. Returns "" or the first rule broken (for InputError).
std::string check_pressure_table(const std::vector<double>& z, const std::vector<double>& P, double L);

}  // namespace nlrheo
