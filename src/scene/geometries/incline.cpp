#include "nlrheo/scene/geometries/incline.hpp"

#include <cmath>

#include "nlrheo/core/param_reader.hpp"

namespace nlrheo {

double InclineParams::bulk_Y(double mu_c) const { return std::tan(theta * M_PI / 180) / mu_c; }

void InclineParams::read(GeometryReader& r) {
  ParamReader& p = r.params();
  h = r.length("h");
  theta = p.get_double("incline.theta");
  if (!(theta > 0 && theta < 90)) r.fail("theta", "must be in (0, 90) degrees");
  phi = p.get_double("incline.phi", phi);
  if (!(phi > 0 && phi <= 1)) r.fail("phi", "must be in (0, 1]");
  r.below_mu_max("theta", std::tan(theta * M_PI / 180));
}

void InclineParams::fill(StressField1D& f, double /*mu_c*/) const {
  // Free surface at z = h: P = phi rho g cos(theta) (h - z) with rho = g = d = 1; the stress
  // ratio is tan(theta) at every depth.
  const double th = theta * M_PI / 180;
  f.tau = std::tan(th) * phi * std::cos(th) * h;  // at the base
  f.origin = VelocityOrigin::FixedBottom;
  for (std::size_t i = 0; i < f.z.size(); ++i)
    f.P[i] = phi * std::cos(th) * (h - f.z[i]), f.mu_a[i] = std::tan(th);
}

}  // namespace nlrheo
