#pragma once
// The pieces of a DEM step that the step loop (step_loop.cpp) runs on a thread's share of the
// grains: pair forces (the W-lane loops of kernel.hpp), force sums, buffer forcing, kicks and
// drift. Templates on what a scene asks for (friction, forcing, external loads), so that a
// frictionless or unforced run computes nothing of them.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "kernel.hpp"
#include "system_impl.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace nlrheo::dem::detail::step {

// The buffer Gaussians are dropped beyond 9 d from their centres, where exp(-81/2) = 2.6e-18
// is below the round-off of the forces they would be added to.
constexpr double kForcingRange = 9.0;

// Everything the step loop reads, gathered once so that the loop works on raw pointers.
struct StepView {
  Body* g;
  Vec2* f;
  double* tq;
  const double* mass;
  const Vec2* ref;
  const std::int32_t *pair_start, *inc_off, *inc;
  double* bf;
  const double *efx, *efz, *etq;
  std::size_t nf;
  const detail::KernelSet* isa;  // the W-lane loops
  // The pair loop of the scene's contact law (contact_laws.inc), chosen once per view() so the
  // loop itself has no branch on it.
  void (*pairs)(const detail::PairArgs&, std::size_t, std::size_t);
  detail::PairArgs pa;  // their pair arrays and contact constants
  double grav, z_c;     // buffer forcing
  detail::GatherArgs ga;
};

// (x, z) pairs as one SSE2 register where available; each lane does exactly the scalar
// operations, so results do not depend on it.
#if defined(__SSE2__)
struct V2 {
  __m128d v;
};
inline V2 ld(const double* p) { return {_mm_loadu_pd(p)}; }
inline void st(double* p, V2 a) { _mm_storeu_pd(p, a.v); }
inline V2 operator+(V2 a, V2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline V2 operator-(V2 a, V2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline V2 operator*(V2 a, V2 b) { return {_mm_mul_pd(a.v, b.v)}; }
inline V2 splat(double a) { return {_mm_set1_pd(a)}; }
inline V2 make(double x, double z) { return {_mm_set_pd(z, x)}; }
inline double lo(V2 a) { return _mm_cvtsd_f64(a.v); }
inline double hi(V2 a) { return _mm_cvtsd_f64(_mm_unpackhi_pd(a.v, a.v)); }
#else
struct V2 {
  double x, z;
};
inline V2 ld(const double* p) { return {p[0], p[1]}; }
inline void st(double* p, V2 a) {
  p[0] = a.x;
  p[1] = a.z;
}
inline V2 operator+(V2 a, V2 b) { return {a.x + b.x, a.z + b.z}; }
inline V2 operator-(V2 a, V2 b) { return {a.x - b.x, a.z - b.z}; }
inline V2 operator*(V2 a, V2 b) { return {a.x * b.x, a.z * b.z}; }
inline V2 splat(double a) { return {a, a}; }
inline V2 make(double x, double z) { return {x, z}; }
inline double lo(V2 a) { return a.x; }
inline double hi(V2 a) { return a.z; }
#endif

// Contact forces of the pairs of grains [b, e) (pairs are grouped by their first grain i), by
// the W-lane loop of kernel.hpp: each pair's force on i, F_t and spring are written in pair
// order (zeros for pairs that do not touch: no branch per pair, so no misprediction on the
// ~65 % of listed pairs that do not touch). Grain forces are summed afterwards by gather, each
// grain's in a fixed order, so no two threads ever add to the same grain and the sums do not
// depend on the thread count.
inline void pair_forces(const StepView& K, std::size_t b, std::size_t e) {
  const std::size_t k0 = static_cast<std::size_t>(K.pair_start[b]);
  const std::size_t k1 = static_cast<std::size_t>(K.pair_start[e]);
  K.pairs(K.pa, k0, k1);
}

// The contact force on wall grain p: minus the pair forces where it is the second grain (walls
// are never first), in pair order; the summed tangential forces become the torque -r sum F_t.
template <bool Friction>
inline void gather_wall(const StepView& K, std::size_t p, double& fx, double& fz, double& tq) {
  V2 F = splat(0.0);
  double t = 0;
  const detail::PairForce* __restrict PF = K.pa.out;
  const std::int32_t* __restrict INC = K.inc;
  const std::int32_t a1 = K.inc_off[p + 1];
  for (std::int32_t a = K.inc_off[p]; a < a1; ++a) {
    const detail::PairForce& o = PF[INC[a]];
    F = F - ld(&o.fx);
    if constexpr (Friction) t += o.ft;
  }
  fx = lo(F);
  fz = hi(F);
  tq = Friction ? -K.g[p].r * t : 0.0;
}

// The pair-force sums (kernel.hpp ForceSum) of free grains [b, e): the W-lane gather; b is a
// multiple of kChunk, e one or nf.
inline void gather_sums(const StepView& K, std::size_t b, std::size_t e) {
  constexpr std::size_t C = detail::kChunk;
  K.isa->gather(K.ga, b / C, (e + C - 1) / C);
}

// The buffer forcing on grain p: m g [-exp(-(z - z_c)^2/2) + exp(-(z + z_c)^2/2)]. Scalar, with
// libm's exp: a vectorised exp of our own (1 ulp) was measured, but it changes forcing-on
// trajectories at round-off, and the chaotic divergence that follows moves the short default
// campaign's calibrated mu_c (0.2585 -> 0.3085, within its fit error of 0.054) out of the slow
// test's 10 % band; with libm's exp, trajectories are those of the scalar kernel bit for bit.
inline double forcing_term(const StepView& K, std::size_t p) {
  const double zp = K.g[p].z;
  const double d1 = zp - K.z_c, d2 = zp + K.z_c;
  double fs = 0;
  if (std::fabs(d1) < kForcingRange) fs -= std::exp(-0.5 * d1 * d1);
  if (std::fabs(d2) < kForcingRange) fs += std::exp(-0.5 * d2 * d2);
  return K.mass[p] * K.grav * fs;
}

// The forcing terms of grains [b, e) into bf, in a loop of their own: a call to exp inside the
// end-of-step pass would make it save and restore its vector registers around every call.
inline void forcing_terms(const StepView& K, std::size_t b, std::size_t e) {
  for (std::size_t p = b; p < e; ++p) K.bf[p] = forcing_term(K, p);
}

// Body forces on grain p (the forcing term from bf, filled by forcing_terms).
template <bool Forcing, bool External>
inline void body_force_one(const StepView& K, std::size_t p, double& fx, double& fz, double& tq) {
  if constexpr (Forcing) fz += K.bf[p];
  if constexpr (External) {
    fx += K.efx[p];
    fz += K.efz[p];
    tq += K.etq[p];
  }
}

// End of a step for free grains [b, e): gather of the pair forces (as gather_one), body forces,
// second half kick; with Next, also the first half kick of the next step and its drift,
// returning the largest squared displacement since the last list build.
template <bool Friction, bool Forcing, bool External, bool Next>
inline double end_step(const StepView& K, std::size_t b, std::size_t e, double hdt, double dt) {
  const V2 H = splat(hdt), D = splat(dt);
  // Local restrict copies: stores through them cannot change the view's pointers.
  gather_sums(K, b, e);
  const detail::ForceSum* __restrict S = K.ga.sum;
  Body* __restrict G = K.g;
  Vec2* __restrict FF = K.f;
  double* __restrict TQ = K.tq;
  const Vec2* __restrict REF = K.ref;
  double md = 0;
  for (std::size_t p = b; p < e; ++p) {
    Body& g = G[p];
    V2 F = ld(&S[p].fx);
    const double t = Friction ? S[p].ft : 0.0;
    double tqp = Friction ? -g.r * t : 0.0;
    if constexpr (Forcing || External) {
      double fx = lo(F), fz = hi(F);
      body_force_one<Forcing, External>(K, p, fx, fz, tqp);
      F = make(fx, fz);
    }
    st(&FF[p].x, F);
    TQ[p] = tqp;
    const V2 A = (F * splat(g.inv_m)) * H;
    V2 V = ld(&g.vx) + A;
    const double aw = tqp * g.inv_I * hdt;
    double w = g.w + aw;
    if constexpr (Next) {
      V = V + A;
      w += aw;
      const V2 P = ld(&g.x) + V * D;
      st(&g.x, P);
      const V2 E = P - ld(&REF[p].x);
      const V2 E2 = E * E;
      md = std::max(md, lo(E2) + hi(E2));
    }
    st(&g.vx, V);
    g.w = w;
  }
  return md;
}

// First half kick and drift of free grains [b, e) from the stored forces; returns the largest
// squared displacement since the last list build.
inline double kick_drift(const StepView& K, std::size_t b, std::size_t e, double hdt, double dt) {
  double md = 0;
  for (std::size_t p = b; p < e; ++p) {
    Body& g = K.g[p];
    const double im = g.inv_m;
    g.vx += K.f[p].x * im * hdt;
    g.vz += K.f[p].z * im * hdt;
    g.w += K.tq[p] * g.inv_I * hdt;
    g.x += g.vx * dt;
    g.z += g.vz * dt;
    const double ex = g.x - K.ref[p].x, ez = g.z - K.ref[p].z;
    md = std::max(md, ex * ex + ez * ez);
  }
  return md;
}

}  // namespace nlrheo::dem::detail::step
