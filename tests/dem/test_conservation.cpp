// Elastic, frictionless grains in a periodic box: energy has no drift, momentum is conserved.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "helpers.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo::dem {
namespace {

// A dense, slightly compressed packing of 10 x 10 polydisperse grains with random velocities.
State dense_box(std::uint64_t seed, double spacing) {
  std::mt19937_64 rng(seed);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  std::vector<testing::Grain> g;
  const int n = 10;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      g.push_back({(a + 0.5) * spacing, (b + 0.5) * spacing, 0.5 * (0.9 + 0.2 * u()), 0.05 * (u() - 0.5),
                   0.05 * (u() - 0.5), 0.0});
  return testing::make_state(g, n * spacing, n * spacing);
}

struct Totals {
  double E, px, pz;
};

Totals totals(const System& sys) {
  const auto& s = sys.state();
  Totals t{sys.kinetic_energy() + sys.elastic_energy(), 0, 0};
  for (std::size_t p = 0; p < s.n_free; ++p) {
    t.px += disk_mass(s.r[p]) * s.vx[p];
    t.pz += disk_mass(s.r[p]) * s.vz[p];
  }
  return t;
}

// A compressed hexagonal crystal of equal disks: every contact stays closed, so the dynamics is
// smooth and velocity Verlet must show no drift at all.
State crystal(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  const double a = 0.98;  // 2 % overlap
  const double h = a * std::sqrt(3.0) / 2;
  const int nx = 10, nz = 10;
  std::vector<testing::Grain> g;
  for (int b = 0; b < nz; ++b)
    for (int c = 0; c < nx; ++c)
      g.push_back(
          {(c + 0.5 * (b % 2) + 0.25) * a, (b + 0.5) * h, 0.5, 0.01 * (u() - 0.5), 0.01 * (u() - 0.5), 0.0});
  return testing::make_state(g, nx * a, nz * h);
}

struct DriftResult {
  double drift, max_dev, E0;
};

// Drift between the mean energy of the first and of the last 1e4 of 1e5 steps: the
// instantaneous energy of velocity Verlet oscillates by O((omega dt)^2) but a symplectic scheme
// does not drift.
DriftResult energy_drift(State s) {
  ContactParams c;
  c.kn = 1e4;
  c.e = 1.0;
  c.mu_p = 0;
  c.n_c = 50;
  System sys(std::move(s), c, Drive{});
  constexpr std::uint64_t kSteps = 100000, kWindow = 10000, kEvery = 10;
  double first = 0, last = 0;
  std::uint64_t nf = 0, nl = 0;
  const double E0 = totals(sys).E;
  double max_dev = 0;
  for (std::uint64_t k = 0; k < kSteps; k += kEvery) {
    sys.advance(kEvery);
    const double E = totals(sys).E;
    max_dev = std::max(max_dev, std::fabs(E - E0) / E0);
    if (k < kWindow) {
      first += E;
      ++nf;
    }
    if (k >= kSteps - kWindow) {
      last += E;
      ++nl;
    }
  }
  first /= static_cast<double>(nf);
  last /= static_cast<double>(nl);
  return {std::fabs(last - first) / first, max_dev, E0};
}

TEST(Conservation, ElasticFrictionlessEnergyDoesNotDrift) {
  // The bound on the relative drift over 1e5 steps.
  constexpr double kMaxDrift = 1e-6;
  const auto r = energy_drift(crystal(5));
  std::printf("crystal: E0 %.10g, windowed drift %.3e, max instantaneous deviation %.3e\n", r.E0, r.drift,
              r.max_dev);
  EXPECT_LT(r.drift, kMaxDrift);
}

// Modified ("shadow") energy of velocity Verlet, conserved to O(dt^4) while no contact opens
// or closes: H~ = H + dt^2/12 v.V''.v - dt^2/24 sum_i |F_i|^2/m_i, with on-step velocities and
// forces. For a pair V = k_n/2 (r_i + r_j - r)^2 and relative velocity u:
// u.V''.u = k_n u_n^2 - (k_n delta/r)(|u|^2 - u_n^2).
double shadow_energy(const System& sys) {
  const auto& s = sys.state();
  const auto pv = sys.pairs();
  const double kn = sys.contact().kn;
  double hvv = 0;
  for (std::size_t k = 0; k < pv.n; ++k) {
    const auto i = static_cast<std::size_t>(pv.i[k]), j = static_cast<std::size_t>(pv.j[k]);
    const double dx = s.x[i] - s.x[j] + pv.sx[k], dz = s.z[i] - s.z[j] + pv.sz[k];
    const double r = std::hypot(dx, dz), ov = s.r[i] + s.r[j] - r;
    if (ov <= 0) continue;
    const double ux = s.vx[i] - s.vx[j], uz = s.vz[i] - s.vz[j];
    const double un = (ux * dx + uz * dz) / r;
    hvv += kn * un * un - kn * ov / r * (ux * ux + uz * uz - un * un);
  }
  double ff = 0;
  for (std::size_t p = 0; p < s.n_free; ++p)
    ff += (s.fx[p] * s.fx[p] + s.fz[p] * s.fz[p]) / disk_mass(s.r[p]);
  const double h = sys.dt();
  return totals(sys).E + h * h / 12 * hvv - h * h / 24 * ff;
}

struct PackingRun {
  double fluct;     ///< rms of E - H~ (the bounded O(dt^2) oscillation), relative to E0
  double secular;   ///< H~: mean of the last 10 % of the run minus that of the first 10 %, relative
  double momentum;  ///< largest change of a momentum component over the run, relative to sum m|v|
};

PackingRun packing_run(double n_c, std::uint64_t steps) {
  ContactParams c;
  c.kn = 1e4;
  c.e = 1.0;
  c.mu_p = 0;
  c.n_c = n_c;
  System sys(dense_box(7, 0.97), c, Drive{});
  constexpr std::uint64_t kEvery = 10;
  const std::uint64_t window = steps / 10;
  const Totals t0 = totals(sys);
  double scale = 0;
  for (std::size_t p = 0; p < sys.state().n_free; ++p)
    scale += disk_mass(sys.state().r[p]) * std::hypot(sys.state().vx[p], sys.state().vz[p]);
  double fl2 = 0, first = 0, last = 0, dp = 0;
  std::uint64_t nf = 0, nl = 0, ns = 0;
  for (std::uint64_t k = 0; k < steps; k += kEvery) {
    sys.advance(kEvery);
    const Totals t = totals(sys);
    const double S = shadow_energy(sys);
    fl2 += (t.E - S) * (t.E - S);
    ++ns;
    if (k < window) {
      first += S;
      ++nf;
    }
    if (k >= steps - window) {
      last += S;
      ++nl;
    }
    dp = std::max({dp, std::fabs(t.px - t0.px), std::fabs(t.pz - t0.pz)});
  }
  first /= static_cast<double>(nf);
  last /= static_cast<double>(nl);
  return {std::sqrt(fl2 / static_cast<double>(ns)) / t0.E, (last - first) / t0.E, dp / scale};
}

// A disordered, overcompressed packing released with random velocities: a hot dense fluid
// (kinetic ~ half of E) where contacts open and close all the time. Two different errors:
//  - the bounded oscillation of the on-step energy E around the shadow energy H~, O((omega dt)^2);
//  - at each opening or closing the force has a kink (k_n delta is continuous, its derivative
//    is not), H~ is only piecewise conserved and jumps by O((omega dt)^2) x the pair's energy,
//    of either sign depending on where in the step the contact starts or ends. (In a head-on
//    collision at integer n_c the entry and exit jumps cancel, since the contact then lasts an
//    integer number of steps; here m_ij and geometry vary and they do not.) Their sum is a
//    random walk, not a systematic drift: measured on five seeds over 1e5 steps at n_c = 50 the
//    secular change of H~ is -7e-4 ... +1.2e-3 with both signs (n_c = 100: -4e-4 ... +6e-4;
//    n_c = 25, beyond the default, is systematically positive, +1.4e-3 ... +1e-2).
// So the 1e-6 bound on the drift over 1e5 steps holds only without contact events (the
// crystal above, 6e-13); with events it is not met at n_c = 50 by some three orders of magnitude,
// and what is tested here is that every error is of the integrator's order:
//  - the oscillation E - H~ is second order in dt (observed order 2.00: 8.8e-5 at n_c = 50,
//    2.2e-5 at 100, 5.6e-6 at 200, 1.4e-6 at 400);
//  - the secular change of H~ over 1e5 steps stays within the spread measured over seeds at
//    n_c = 50 (and at n_c = 100 over the same physical time). A missed contact, an energy term
//    without a force or damping at e = 1 would show as jumps or a drift that do not shrink with
//    dt; a brute-force check of every step (all pairs, minimum image) found none.
TEST(Conservation, ElasticFrictionlessRandomPackingErrorsAreSecondOrder) {
  const std::uint64_t steps50 = 100000;
  const auto a = packing_run(50, steps50);
  const auto b = packing_run(100, 2 * steps50);  // same physical time
  const double order_fluct = std::log2(a.fluct / b.fluct);
  std::printf(
      "random packing, n_c 50: rms(E - H~) %.3e, secular change of H~ %+.3e, "
      "momentum %.1e\n",
      a.fluct, a.secular, a.momentum);
  std::printf(
      "random packing, n_c 100: rms(E - H~) %.3e, secular change of H~ %+.3e, "
      "momentum %.1e\n",
      b.fluct, b.secular, b.momentum);
  std::printf("observed order of the oscillation: %.2f\n", order_fluct);
  EXPECT_LT(a.fluct, 2e-4);
  EXPECT_NEAR(order_fluct, 2.0, 0.3);
  // Measured spread of the secular change over seeds at n_c = 50 (see above), with margin.
  EXPECT_LT(std::fabs(a.secular), 3e-3);
  EXPECT_LT(std::fabs(b.secular), 3e-3);
  // Momentum: the e = 1, mu_p = 0 case of MomentumToRoundOff below; the round-off walk of
  // 1e5-2e5 steps reaches ~1e-12 of the initial sum m|v| (small: the overlaps only then turn
  // into motion).
  EXPECT_LT(a.momentum, 5e-12);
  EXPECT_LT(b.momentum, 5e-12);
}

TEST(Conservation, MomentumToRoundOff) {
  ContactParams c;
  c.kn = 1e4;
  c.e = 0.8;
  c.mu_p = 0.4;  // friction and damping do not change total momentum either
  c.n_c = 50;
  System sys(dense_box(11, 0.97), c, Drive{});
  const Totals t0 = totals(sys);
  double scale = 0;
  for (std::size_t p = 0; p < sys.state().n_free; ++p)
    scale += disk_mass(sys.state().r[p]) * std::hypot(sys.state().vx[p], sys.state().vz[p]);
  sys.advance(20000);
  const Totals t1 = totals(sys);
  // Pair forces enter both grains with exactly opposite signs; what remains is the round-off
  // of summing ~1e2 terms per step over 2e4 steps.
  constexpr double kRoundOff = 1e-12;
  EXPECT_LT(std::fabs(t1.px - t0.px), kRoundOff * scale);
  EXPECT_LT(std::fabs(t1.pz - t0.pz), kRoundOff * scale);
  std::printf("momentum change: %.3e %.3e (scale %.3e)\n", t1.px - t0.px, t1.pz - t0.pz, scale);
}

TEST(Conservation, FrictionlessEnergyHasNoTangentialSpring) {
  // A state carrying tangential history (e.g. from a frictional run) restored with mu_p = 0:
  // no tangential force acts, so no tangential spring energy may be counted either.
  ContactParams fr;
  fr.e = 1.0;
  fr.mu_p = 0.4;
  System a(dense_box(3, 0.97), fr, Drive{});
  a.advance(200);
  ASSERT_FALSE(a.state().history.empty());
  ContactParams c = fr;
  c.mu_p = 0;
  System b(a.state(), c, Drive{});
  double E = 0;
  const auto& s = b.state();
  const auto pv = b.pairs();
  for (std::size_t k = 0; k < pv.n; ++k) {
    const auto i = static_cast<std::size_t>(pv.i[k]), j = static_cast<std::size_t>(pv.j[k]);
    const double ov = s.r[i] + s.r[j] - std::hypot(s.x[i] - s.x[j] + pv.sx[k], s.z[i] - s.z[j] + pv.sz[k]);
    if (ov > 0) E += 0.5 * c.kn * ov * ov;
  }
  EXPECT_NEAR(b.elastic_energy(), E, 1e-12 * E);
}

TEST(Conservation, BoxTooSmallForTheNeighbourListIsRefused) {
  // One periodic image per pair is kept between rebuilds: below 2 (2 r_max + skin) another
  // image could come into contact unseen.
  using testing::Grain;
  ContactParams c;
  EXPECT_THROW(System(testing::make_state({Grain{0.5, 0.5, 0.5}, Grain{1.6, 0.5, 0.5}}, 2.3, 20), c, Drive{}),
               InputError);
  EXPECT_NO_THROW(System(testing::make_state({Grain{0.5, 0.5, 0.5}, Grain{1.6, 0.5, 0.5}}, 2.4, 2.3), c,
                         Drive{WallMode::kVelocity}));
}

TEST(Conservation, ResultsDoNotDependOnThreadCount) {
  ContactParams c;
  c.kn = 1e4;
  c.e = 0.9;
  c.mu_p = 0.4;
  System one(dense_box(3, 0.97), c, Drive{}, 1);
  System two(dense_box(3, 0.97), c, Drive{}, 2);
  one.advance(3000);
  two.advance(3000);
  for (std::size_t p = 0; p < one.state().size(); ++p) {
    ASSERT_EQ(one.state().x[p], two.state().x[p]);
    ASSERT_EQ(one.state().w[p], two.state().w[p]);
  }
}

}  // namespace
}  // namespace nlrheo::dem
