// Two-grain head-on collision against the closed form of the linear spring–dashpot.
#include <cmath>

#include <gtest/gtest.h>

#include "helpers.hpp"

namespace nlrheo::dem {
namespace {

// The acceptance bound: restitution and contact time within 1 % of the closed form.
constexpr double kRelTol = 0.01;

struct CollisionResult {
  double restitution, contact_time, t_c_closed;
};

// Grains approach along x in a periodic box (no walls). Entry and exit times come from the
// free-flight trajectories before and after the contact (exact straight lines), so the
// measured contact time is not quantised by dt.
CollisionResult collide(double r1, double r2, double e, double v) {
  using testing::Grain;
  const double L = 20;
  const double gap0 = 0.05;  // initial surface gap [d]
  const double x1 = 5.0, x2 = x1 + r1 + r2 + gap0;
  State s = testing::make_state({Grain{x1, 10, r1, v}, Grain{x2, 10, r2, -v}}, L, L);
  ContactParams c;
  c.kn = 1e4;
  c.e = e;
  c.mu_p = 0;
  c.n_c = 50;
  Drive d;  // no walls
  System sys(std::move(s), c, d);
  const double dt = sys.dt();
  const double m1 = disk_mass(r1), m2 = disk_mass(r2);
  const double t_c = contact_time(c.kn, e, m1 * m2 / (m1 + m2));

  const double t_in = gap0 / (2 * v);  // free flight until touching
  // Step until separated, then one more step in free flight.
  double t = 0;
  bool touched = false;
  for (int k = 0; k < 100000; ++k) {
    sys.advance(1);
    t += dt;
    const auto& st = sys.state();
    const double gap = (st.x[1] - st.x[0]) - (r1 + r2);
    if (gap < 0) touched = true;
    if (touched && gap > 0) break;
  }
  const auto& st = sys.state();
  const double vrel = st.vx[1] - st.vx[0];  // > 0 after the collision
  const double gap = (st.x[1] - st.x[0]) - (r1 + r2);
  const double t_out = t - gap / vrel;
  return {vrel / (2 * v), t_out - t_in, t_c};
}

TEST(Collision, EqualSizesMatchClosedForm) {
  const double e = 0.9;
  const auto r = collide(0.5, 0.5, e, 0.1);
  EXPECT_NEAR(r.restitution / e, 1.0, kRelTol);
  EXPECT_NEAR(r.contact_time / r.t_c_closed, 1.0, kRelTol);
  RecordProperty("restitution_rel_error", std::to_string(r.restitution / e - 1));
  RecordProperty("contact_time_rel_error", std::to_string(r.contact_time / r.t_c_closed - 1));
  std::printf("equal: e %.6f (rel err %.2e), t_c %.6f vs %.6f (rel err %.2e)\n", r.restitution,
              r.restitution / e - 1, r.contact_time, r.t_c_closed, r.contact_time / r.t_c_closed - 1);
}

TEST(Collision, UnequalSizesMatchClosedForm) {
  const double e = 0.9;
  const auto r = collide(0.4, 0.6, e, 0.1);
  EXPECT_NEAR(r.restitution / e, 1.0, kRelTol);
  EXPECT_NEAR(r.contact_time / r.t_c_closed, 1.0, kRelTol);
  std::printf("unequal: e %.6f (rel err %.2e), t_c %.6f vs %.6f (rel err %.2e)\n", r.restitution,
              r.restitution / e - 1, r.contact_time, r.t_c_closed, r.contact_time / r.t_c_closed - 1);
}

TEST(Collision, LowRestitutionAndElastic) {
  for (double e : {0.5, 1.0}) {
    const auto r = collide(0.45, 0.55, e, 0.2);
    EXPECT_NEAR(r.restitution / e, 1.0, kRelTol) << "e = " << e;
    EXPECT_NEAR(r.contact_time / r.t_c_closed, 1.0, kRelTol) << "e = " << e;
  }
}

TEST(Collision, WallGrainActsAsInfiniteMass) {
  // A free grain hits a bottom-wall grain head-on: the wall does not recoil, and the closed
  // form holds with m_eff = m of the free grain.
  using testing::Grain;
  const double r = 0.5, R = 0.6, v = 0.1, gap0 = 0.05, e = 0.9;
  State s =
      testing::make_state({Grain{5, R + r + gap0, r, 0, -v}, Grain{5, 0, R, 0, 0, 0, GrainType::kBottomWall},
                           Grain{5, 50, R, 0, 0, 0, GrainType::kTopWall}},
                          20);
  ContactParams c;
  c.e = e;
  c.mu_p = 0.4;
  Drive d;
  d.mode = WallMode::kVelocity;
  d.P_w = 0;
  System sys(std::move(s), c, d);
  const double dt = sys.dt();
  double t = 0;
  bool touched = false;
  for (int k = 0; k < 100000; ++k) {
    sys.advance(1);
    t += dt;
    const double gap = sys.state().z[0] - sys.state().z[1] - (r + R);
    if (gap < 0) touched = true;
    if (touched && gap > 0) break;
  }
  const auto& st = sys.state();
  const double gap = st.z[0] - st.z[1] - (r + R);
  const double t_c = t - gap / st.vz[0] - gap0 / v;
  EXPECT_EQ(st.z[1], 0.0);  // the bottom wall does not move
  EXPECT_NEAR(st.vz[0] / v / e, 1.0, kRelTol);
  EXPECT_NEAR(t_c / contact_time(c.kn, e, disk_mass(r)), 1.0, kRelTol);
  EXPECT_EQ(st.vx[0], 0.0);  // head-on: no tangential force
}

TEST(Collision, TimeStepFromStiffestPair) {
  // dt = t_c(lightest pair) / n_c, independent of the impact speed.
  using testing::Grain;
  State s = testing::make_state({Grain{2, 5, 0.4}, Grain{8, 5, 0.6}}, 20, 20);
  ContactParams c;
  c.kn = 1e4;
  c.e = 0.9;
  c.n_c = 50;
  System sys(std::move(s), c, Drive{});
  const double m = disk_mass(0.4);
  EXPECT_DOUBLE_EQ(sys.dt(), contact_time(1e4, 0.9, 0.5 * m) / 50);
}

}  // namespace
}  // namespace nlrheo::dem
