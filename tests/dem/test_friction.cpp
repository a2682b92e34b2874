// A grain pressed on a wall grain under a tangential load: it sticks below the Coulomb
// threshold mu_p F_N and slides above it.
#include <cmath>

#include <gtest/gtest.h>

#include "helpers.hpp"

namespace nlrheo::dem {
namespace {

struct SlideResult { double max_disp, vx, expected_vx, time; };

// Free grain (r = 0.5) on top of one large bottom-wall grain (R = 50, a nearly flat wall, so
// that the contact normal tilts by only dx/R while the grain slides); a far-away top-wall grain with P_w = 0
// completes the wall set-up. Loads on the free grain: F_N down, F_x along x applied at the
// contact point (force at the centre plus the torque r F_x), so that a sticking contact is in
// static equilibrium: no rolling, the tangential spring alone holds the load. The normal and
// tangential springs start at their equilibrium stretch, so there is no loading overshoot.
SlideResult load_grain(double load_ratio) {
  using testing::Grain;
  const double r = 0.5, kn = 1e4, mu = 0.4, F_N = 1.0;
  const double F_x = load_ratio * mu * F_N;
  const double delta0 = F_N / kn;
  const double R = 50;
  State s = testing::make_state({Grain{5, r + R - delta0, r},
                                 Grain{5, 0, R, 0, 0, 0, GrainType::kBottomWall},
                                 Grain{5, 200, r, 0, 0, 0, GrainType::kTopWall}},
                                20);
  s.x_ref = s.x;
  s.z_ref = s.z;
  // Spring pre-stretched to hold F_x: force on the grain along t = (-1, 0) is F_t t = -F_x.
  const double kt = 0.5 * kn;
  s.history = {{0, 1, -std::min(F_x, mu * F_N) / kt}};
  ContactParams c;
  c.kn = kn;
  c.e = 0.9;
  c.mu_p = mu;
  Drive d;
  d.mode = WallMode::kVelocity;
  d.U_w = 0;
  d.P_w = 0;
  System sys(std::move(s), c, d);
  sys.set_external_load({F_x, 0, 0}, {-F_N, 0, 0}, {r * F_x, 0, 0});
  const double x0 = sys.state().x[0];
  const std::uint64_t steps = 2000;
  double max_disp = 0;
  for (std::uint64_t k = 0; k < steps; k += 10) {
    sys.advance(10);
    max_disp = std::max(max_disp, std::fabs(sys.state().x[0] - x0));
  }
  const double T = static_cast<double>(steps) * sys.dt();
  const double a = (F_x - mu * F_N) / disk_mass(r);
  return {max_disp, sys.state().vx[0], a * T, T};
}

TEST(Friction, SticksBelowCoulombThreshold) {
  const auto res = load_grain(0.95);
  // A sticking contact moves only by the elastic adjustment of the springs (~F/k ~ 1e-4 d).
  constexpr double kStickDisp = 1e-4;
  EXPECT_LT(res.max_disp, kStickDisp);
  EXPECT_LT(std::fabs(res.vx), 1e-6);
}

TEST(Friction, SlidesAboveCoulombThreshold) {
  const auto res = load_grain(1.05);
  // Sliding: m a = F_x - mu F_N. The grain moves ~0.02 d, tilting the contact normal by
  // 0.02/R = 4e-4 rad, whose share of F_N is 2 % of the net force.
  constexpr double kRel = 0.03;
  EXPECT_GT(res.max_disp, 1e-3);
  EXPECT_NEAR(res.vx / res.expected_vx, 1.0, kRel);
  std::printf("sliding: vx %.6g expected %.6g after t = %.3f\n", res.vx, res.expected_vx, res.time);
}

TEST(Friction, FrictionlessGrainsSlideUnderAnyLoad) {
  using testing::Grain;
  State s = testing::make_state({Grain{5, 1 - 1e-4, 0.5},
                                 Grain{5, 0, 0.5, 0, 0, 0, GrainType::kBottomWall},
                                 Grain{5, 50, 0.5, 0, 0, 0, GrainType::kTopWall}},
                                20);
  ContactParams c;
  c.mu_p = 0;
  Drive d;
  d.mode = WallMode::kVelocity;
  d.P_w = 0;
  System sys(std::move(s), c, d);
  sys.set_external_load({0.01, 0, 0}, {-1, 0, 0}, {});
  sys.advance(2000);
  EXPECT_GT(sys.state().vx[0], 0.9 * 0.01 / disk_mass(0.5) * 2000 * sys.dt());
}

}  // namespace
}  // namespace nlrheo::dem
