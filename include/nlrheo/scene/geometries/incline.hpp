#pragma once
/// [incline]: a gravity-driven layer on a rough base, z in [0, h], free surface at h (units rho g d):
/// P = phi cos(theta) (h - z), and the stress ratio tan(theta) at every depth. The stress parameter
/// is theta itself (not proportional to the stress: no velocity control).
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct InclineParams {
  static constexpr GeometryTraits kTraits{.name = "incline",
                                          .table = "incline",
                                          .stress_key = "theta",
                                          .bottom_wall = "dirichlet",
                                          .top_wall = "neumann"};

  double h = 20, theta = 25, phi = 0.6;  ///< thickness (d), angle (degrees), packing fraction

  double& stress_parameter() { return theta; }
  double bulk_Y(double mu_c) const;  ///< tan(theta)/mu_c
  void read(GeometryReader& r);
  Span span() const { return {0, h}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
