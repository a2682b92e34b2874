#include "nlrheo/scene/geometries/annulus.hpp"

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/value_ranges.hpp"

namespace nlrheo {

void AnnulusParams::read(GeometryReader& r) {
  ParamReader& p = r.params();
  R_i = r.length("R_i");
  R_o = p.get_double("annulus.R_o");
  if (!(R_o > R_i)) r.fail("R_o", fmt::format("must be > annulus.R_i = {}", R_i));
  p.in_range("annulus.R_o", R_o, ranges::kLength);
  P = r.scale("P", P);
  r.stress_or_velocity("Y_i", "U_i", Y_i);
  if (!r.velocity_control()) r.below_mu_max("Y_i", Y_i * r.mu_c());
}

void AnnulusParams::fill(StressField1D& f, double mu_c) const {
  // Torque balance: tau r^2 = const; tau at R_i is Y_i mu_c P.
  f.tau = Y_i * mu_c * P;
  f.origin = VelocityOrigin::FixedOuter;
  for (std::size_t i = 0; i < f.z.size(); ++i) {
    const double q = R_i / f.z[i];
    f.P[i] = P, f.mu_a[i] = f.tau * q * q / P;
  }
  f.r = f.z;
}

}  // namespace nlrheo
