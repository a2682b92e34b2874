#pragma once
/// [annulus]: annular Couette, r in [R_i, R_o], uniform P, torque balance tau ~ 1/r^2; the inner
/// wall moves, the outer one is fixed (bottom = inner, top = outer).
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct AnnulusParams {
  static constexpr GeometryTraits kTraits{.name = "annulus",
                                          .table = "annulus",
                                          .stress_key = "Y_i",
                                          .velocity_key = "U_i",
                                          .bottom_wall = "local",
                                          .top_wall = "neumann",
                                          .polar = true};

  double R_i = 20, R_o = 60, P = 1, Y_i = 1.5;  ///< radii (d), pressure, Y at the inner wall

  double& stress_parameter() { return Y_i; }
  double bulk_Y(double /*mu_c*/) const { return Y_i; }
  void read(GeometryReader& r);
  Span span() const { return {R_i, R_o}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
