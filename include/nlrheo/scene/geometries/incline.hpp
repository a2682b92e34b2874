#pragma once
/// [incline]: a gravity-driven layer on a rough base, z in [0, h], free surface at h (units rho g d):
/// P = phi cos(theta) (h - z), and the stress ratio tan(theta) at every depth. The stress parameter
/// is theta itself (not proportional to the stress: no velocity control).
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct InclineParams {
  static constexpr const char* kName = "incline";
  static constexpr const char* kTable = "incline";
  static constexpr const char* kStressKey = "theta";
  static constexpr const char* kVelocityKey = nullptr;
  static constexpr const char* kBottomWall = "dirichlet";
  static constexpr const char* kTopWall = "neumann";
  static constexpr bool kPolar = false, kSymmetric = false;

  double h = 20, theta = 25, phi = 0.6;  ///< thickness (d), angle (degrees), packing fraction

  double& stress_parameter() { return theta; }
  double bulk_Y(double mu_c) const;  ///< tan(theta)/mu_c
  void read(GeometryReader& r);
  Span span() const { return {0, h}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
