#pragma once
/// [chute]: a vertical chute, z in [-W/2, W/2]: the weight is carried by the walls, so tau is
/// linear across the gap and zero in the middle, where the downward velocity peaks.
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct ChuteParams {
  static constexpr GeometryTraits kTraits{.name = "chute",
                                          .table = "chute",
                                          .stress_key = "Y_w",
                                          .bottom_wall = "local",
                                          .top_wall = "local",
                                          .symmetric = true};

  double W = 40, P = 1, Y_w = 1.5;  ///< gap (d), pressure, Y at the walls

  double& stress_parameter() { return Y_w; }
  double bulk_Y(double /*mu_c*/) const { return Y_w; }
  void read(GeometryReader& r);
  Span span() const { return {-W / 2, W / 2}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
