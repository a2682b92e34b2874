#include "nlrheo/scene/geometries/planar_gravity.hpp"

namespace nlrheo {

void PlanarGravityParams::read(GeometryReader& r) {
  L = r.length("L");
  P_top = r.scale("P_top", P_top);
  phi_g = r.scale("phi_g", std::nullopt, /*allow_zero=*/true);
  r.stress_or_velocity("Y_top", "U_w", Y_top);
  if (!r.velocity_control()) r.below_mu_max("Y_top", Y_top * r.mu_c());
}

void PlanarGravityParams::fill(StressField1D& f, double mu_c) const {
  f.tau = Y_top * mu_c * P_top;
  f.origin = VelocityOrigin::FixedBottom;
  for (std::size_t i = 0; i < f.z.size(); ++i) {
    f.P[i] = P_top + phi_g * (L - f.z[i]);
    f.mu_a[i] = f.tau / f.P[i];
  }
}

}  // namespace nlrheo
