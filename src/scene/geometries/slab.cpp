#include "nlrheo/scene/geometries/slab.hpp"

namespace nlrheo {

void SlabParams::read(GeometryReader& r) {
  L = r.length("L", L);
  P = r.scale("P", P);
  r.stress_or_velocity("Y", "U_w", Y);
  if (!r.velocity_control()) r.below_mu_max("Y", Y * r.mu_c());
}

void SlabParams::fill(StressField1D& f, double mu_c) const {
  f.tau = Y * mu_c * P;
  for (std::size_t i = 0; i < f.z.size(); ++i) f.P[i] = P, f.mu_a[i] = f.tau / P;
}

}  // namespace nlrheo
