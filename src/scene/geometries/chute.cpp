#include "nlrheo/scene/geometries/chute.hpp"

#include <cmath>

#include "nlrheo/core/param_reader.hpp"

namespace nlrheo {

void ChuteParams::read(GeometryReader& r) {
  ParamReader& p = r.params();
  W = r.length("W");
  P = r.scale("P", P);
  Y_w = p.get("chute.Y_w", rules::positive);
  r.below_mu_max("Y_w", Y_w * r.mu_c());
}

void ChuteParams::fill(StressField1D& f, double mu_c) const {
  // Weight balanced by the walls: tau linear across the gap, zero in the middle; the flow is
  // downward, so u peaks at the centre: du/dz = -sign(z) gamma_dot.
  f.tau = Y_w * mu_c * P;
  f.origin = VelocityOrigin::FixedBottom;
  for (std::size_t i = 0; i < f.z.size(); ++i) {
    f.P[i] = P, f.mu_a[i] = f.tau * std::fabs(2 * f.z[i] / W) / P;
    f.sign[i] = f.z[i] > 0 ? -1.0 : 1.0;
  }
}

}  // namespace nlrheo
