// Elastic, frictionless grains in a periodic box: energy has no drift, momentum is conserved.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "helpers.hpp"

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
      g.push_back({(a + 0.5) * spacing, (b + 0.5) * spacing, 0.5 * (0.9 + 0.2 * u()),
                   0.05 * (u() - 0.5), 0.05 * (u() - 0.5), 0.0});
  return testing::make_state(g, n * spacing, n * spacing);
}

struct Totals { double E, px, pz; };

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
      g.push_back({(c + 0.5 * (b % 2) + 0.25) * a, (b + 0.5) * h, 0.5, 0.01 * (u() - 0.5),
                   0.01 * (u() - 0.5), 0.0});
  return testing::make_state(g, nx * a, nz * h);
}

struct DriftResult { double drift, max_dev, E0; };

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
    if (k < kWindow) { first += E; ++nf; }
    if (k >= kSteps - kWindow) { last += E; ++nl; }
  }
  first /= static_cast<double>(nf);
  last /= static_cast<double>(nl);
  return {std::fabs(last - first) / first, max_dev, E0};
}

TEST(Conservation, ElasticFrictionlessEnergyDoesNotDrift) {
  // The bound on the relative drift over 1e5 steps.
  constexpr double kMaxDrift = 1e-6;
  const auto r = energy_drift(crystal(5));
  std::printf("crystal: E0 %.10g, windowed drift %.3e, max instantaneous deviation %.3e\n",
              r.E0, r.drift, r.max_dev);
  EXPECT_LT(r.drift, kMaxDrift);
}

TEST(Conservation, ElasticFrictionlessRandomPackingStaysBounded) {
  // In a disordered packing contacts open and close between steps; each such event carries an
  // O(dt^2) energy error of random sign (the force has a kink at zero overlap), measured here
  // at a few 1e-4 over 1e5 steps at n_c = 50. The bound guards against a systematic error
  // (e.g. a wrong half-step velocity), which shows as a drift of order 1e-2 and more.
  constexpr double kMaxEventDrift = 2e-3;
  const auto r = energy_drift(dense_box(7, 0.97));
  std::printf("random packing: E0 %.10g, windowed drift %.3e, max deviation %.3e\n", r.E0,
              r.drift, r.max_dev);
  EXPECT_LT(r.drift, kMaxEventDrift);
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
