// A grain pressed on a wall grain under a tangential load: it sticks below the Coulomb
// threshold mu_p F_N and slides above it.
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "helpers.hpp"

namespace nlrheo::dem {
namespace {

struct SlideResult {
  double max_disp, vx, expected_vx, time;
};

// A free grain (r = 0.5, initial x-velocity vx0) resting with its equilibrium overlap F_N/k_n on
// one large bottom-wall grain (R = 50, a nearly flat wall), pressed by the external load F_N; a
// far-away top-wall grain with P_w = 0 completes the wall set-up. `history` pre-stretches the
// tangential spring; the caller adds the tangential loads (set_external_load replaces them all).
System grain_on_flat_wall(const ContactParams& c, double F_N, double vx0,
                          std::vector<State::History> history) {
  using testing::Grain;
  const double r = 0.5, R = 50, delta0 = F_N / c.kn;
  State s =
      testing::make_state({Grain{5, r + R - delta0, r, vx0}, Grain{5, 0, R, 0, 0, 0, GrainType::kBottomWall},
                           Grain{5, 200, r, 0, 0, 0, GrainType::kTopWall}},
                          20);
  s.x_ref = s.x;
  s.z_ref = s.z;
  s.history = std::move(history);
  Drive d;
  d.mode = WallMode::kVelocity;
  d.U_w = 0;
  d.P_w = 0;
  return System(std::move(s), c, d);
}

// Free grain (r = 0.5) on top of one large bottom-wall grain (R = 50, a nearly flat wall, so
// that the contact normal tilts by only dx/R while the grain slides); a far-away top-wall grain with P_w = 0
// completes the wall set-up. Loads on the free grain: F_N down, F_x along x applied at the
// contact point (force at the centre plus the torque r F_x), so that a sticking contact is in
// static equilibrium: no rolling, the tangential spring alone holds the load. The normal and
// tangential springs start at their equilibrium stretch, so there is no loading overshoot.
SlideResult load_grain(double load_ratio, double damp_t = 0) {
  const double r = 0.5, kn = 1e4, mu = 0.4, F_N = 1.0;
  const double F_x = load_ratio * mu * F_N;
  ContactParams c;
  c.kn = kn;
  c.e = 0.9;
  c.mu_p = mu;
  c.damp_t = damp_t;
  // Spring pre-stretched to hold F_x: force on the grain along t = (-1, 0) is F_t t = -F_x.
  const double kt = 0.5 * kn;
  System sys = grain_on_flat_wall(c, F_N, 0.0, {{0, 1, -std::min(F_x, mu * F_N) / kt}});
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

TEST(Friction, TangentialDashpotKeepsTheCoulombThreshold) {
  // A dashpot acts only on the slip velocity: the static contact still holds 0.95 of the
  // Coulomb load, and a sliding one still feels exactly mu_p F_N (the spring is rescaled so that
  // spring plus dashpot give the cap).
  const auto stick = load_grain(0.95, 0.5);
  EXPECT_LT(stick.max_disp, 1e-4);
  EXPECT_LT(std::fabs(stick.vx), 1e-6);
  const auto slide = load_grain(1.05, 0.5);
  EXPECT_GT(slide.max_disp, 1e-3);
  EXPECT_NEAR(slide.vx / slide.expected_vx, 1.0, 0.03);
}

// A stuck contact set oscillating: the grain (on the same flat wall grain, pressed by F_N)
// starts with a slip velocity s = v_x + r w = v0 and a relaxed spring. The slip obeys
//   m_t s'' + c_t s' + k_t s = 0,   m_t = m / (1 + m r^2 / I) = m / 3 (a disk),
// c_t = damp_t c_ij, c_ij = 2 zeta sqrt(m k_n) (a wall pair), k_t = k_n / 2, so its damping
// ratio is zeta_t = damp_t zeta sqrt(6), and successive maxima of s fall by
// exp(-2 pi zeta_t / sqrt(1 - zeta_t^2)), one damped period 2 pi / (omega_t sqrt(1 - zeta_t^2))
// apart, omega_t = sqrt(k_t / m_t).
struct Ring {
  double decrement, period;
};

Ring ring_down(double damp_t, double e, double n_c) {
  const double r = 0.5, kn = 1e4, F_N = 1.0, v0 = 1e-3;
  ContactParams c;
  c.kn = kn;
  c.e = e;
  c.mu_p = 10;  // never slides: the spring force stays ~0.04, the cap is 10
  c.damp_t = damp_t;
  c.n_c = n_c;
  System sys = grain_on_flat_wall(c, F_N, v0, {});
  sys.set_external_load({0, 0, 0}, {-F_N, 0, 0}, {0, 0, 0});
  // Maxima of s, located to a fraction of a step by the parabola through three samples.
  std::vector<double> peak_s, peak_t;
  double s2 = 0, s1 = 0;
  for (int k = 0; k < 20000 && peak_s.size() < 3; ++k) {
    sys.advance(1);
    const double s0 = sys.state().vx[0] + r * sys.state().w[0];
    if (k >= 2 && s1 > s2 && s1 >= s0 && s1 > 0) {
      const double den = s2 - 2 * s1 + s0;
      const double off = 0.5 * (s2 - s0) / den;
      peak_s.push_back(s1 - 0.25 * (s2 - s0) * off);
      peak_t.push_back((k - 1 + off) * sys.dt());
    }
    s2 = s1;
    s1 = s0;
  }
  if (peak_s.size() < 3) return {0, 0};
  return {std::log(peak_s[2] / peak_s[1]), peak_t[2] - peak_t[1]};
}

TEST(Friction, TangentialDashpotDampsTheStuckOscillationAsClosedForm) {
  // The dashpot sees the half-step velocity (as the normal one, and LAMMPS), so with damping the
  // error is first order in dt: it halves with dt (n_c 50 -> 100 -> 200). Undamped, the
  // oscillation keeps its amplitude and the period is second-order accurate.
  const double e = 0.5, kn = 1e4, m = disk_mass(0.5);
  const double omega_t = std::sqrt(0.5 * kn / (m / 3));
  const Ring free = ring_down(0.0, e, 50);
  EXPECT_NEAR(free.decrement, 0.0, 1e-6);
  EXPECT_NEAR(free.period * omega_t / (2 * M_PI), 1.0, 1e-3);
  for (double damp_t : {0.2, 0.6}) {
    const double zt = damp_t * damping_ratio(e) * std::sqrt(6.0);
    const double root = std::sqrt(1 - zt * zt);
    const double dec = -2 * M_PI * zt / root, period = 2 * M_PI / (omega_t * root);
    std::vector<double> err_dec, err_period;
    for (double n_c : {50.0, 100.0, 200.0}) {
      const Ring ring = ring_down(damp_t, e, n_c);
      ASSERT_GT(ring.period, 0) << damp_t;
      err_dec.push_back(ring.decrement / dec - 1);
      err_period.push_back(ring.period / period - 1);
      std::printf("damp_t %.1f (zeta_t %.4f), n_c %3.0f: decrement %+.3e, period %+.3e relative\n", damp_t,
                  zt, n_c, err_dec.back(), err_period.back());
    }
    for (std::size_t q = 1; q < 3; ++q) {
      EXPECT_NEAR(err_dec[q] / err_dec[q - 1], 0.5, 0.1) << damp_t << " n_c step " << q;
      EXPECT_NEAR(err_period[q] / err_period[q - 1], 0.5, 0.1) << damp_t << " n_c step " << q;
    }
    EXPECT_LT(std::fabs(err_dec[2]), 5e-3) << damp_t;
    EXPECT_LT(std::fabs(err_period[2]), 5e-3) << damp_t;
  }
}

TEST(Friction, FrictionlessGrainsSlideUnderAnyLoad) {
  using testing::Grain;
  State s = testing::make_state({Grain{5, 1 - 1e-4, 0.5}, Grain{5, 0, 0.5, 0, 0, 0, GrainType::kBottomWall},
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
