#pragma once
/// [slab]: uniform stress P, tau = Y mu_c P, z in [0, L].
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct SlabParams {
  static constexpr GeometryTraits kTraits{.name = "slab",
                                          .table = "slab",
                                          .stress_key = "Y",
                                          .velocity_key = "U_w",
                                          .bottom_wall = "local",
                                          .top_wall = "local"};

  double L = 20, Y = 1.1, P = 1;

  double& stress_parameter() { return Y; }
  double bulk_Y(double /*mu_c*/) const { return Y; }
  void read(GeometryReader& r);
  Span span() const { return {0, L}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
