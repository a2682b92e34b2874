#pragma once
/// [annulus]: annular Couette, r in [R_i, R_o], uniform P, torque balance tau ~ 1/r^2; the inner
/// wall moves, the outer one is fixed (bottom = inner, top = outer).
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

struct AnnulusParams {
  static constexpr const char* kName = "annulus";
  static constexpr const char* kTable = "annulus";
  static constexpr const char* kStressKey = "Y_i";
  static constexpr const char* kVelocityKey = "U_i";
  static constexpr const char* kBottomWall = "local";
  static constexpr const char* kTopWall = "neumann";
  static constexpr bool kPolar = true, kSymmetric = false;

  double R_i = 20, R_o = 60, P = 1, Y_i = 1.5;  ///< radii (d), pressure, Y at the inner wall

  double& stress_parameter() { return Y_i; }
  double bulk_Y(double /*mu_c*/) const { return Y_i; }
  void read(GeometryReader& r);
  Span span() const { return {R_i, R_o}; }
  void fill(StressField1D& f, double mu_c) const;
};

}  // namespace nlrheo
