#pragma once
/// [planar_gravity]: plane shear under gravity, z in [0, L]: P = P_top + phi_g (L - z), uniform
/// tau; the top wall moves, the bottom is fixed.
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct PlanarGravityParams {
  static constexpr GeometryTraits kTraits{.name = "planar_gravity",
                                          .table = "planar_gravity",
                                          .stress_key = "Y_top",
                                          .velocity_key = "U_w",
                                          .bottom_wall = "neumann",
                                          .top_wall = "local"};

  double L = 40, P_top = 1, phi_g = 0.05,
         Y_top = 1.5;  ///< depth, top pressure, weight per volume, Y at the top

  double& stress_parameter() { return Y_top; }
  double bulk_Y(double /*mu_c*/) const { return Y_top; }
  void read(GeometryReader& r);
  Span span() const { return {0, L}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
