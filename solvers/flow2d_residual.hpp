#pragma once
// The coupled anti-plane flow's discrete equations at one cell (docs/numerics.md#coupled-flows),
// written once as a template over the number type: doubles give the residual, ad::Dual the exact
// Jacobian row. Plain C++ over a 5-cell stencil, so tests check it without PETSc.
//
// Finite volumes on cell centres. Unknowns per cell: the velocity variable a0 (v itself, or phi
// with v = Omega (1 + tanh phi)/2), a1 = ln I (gradient law) or ln g (NGF), and, for the
// gradient law, a2 = ln mu (mu = |tau|/P > 0: the momentum operator stays positive, which a
// guess or a Newton iterate with mu <= 0 would break). Rows:
//   momentum    (sum over faces w_f tau_f + f V) / (P mu_ref sum w_f),  tau_f = K_f (dv/dn)_f,
//               K = c P mu/|gamma_dot| per cell (gradient: c sqrt(P) e^{a2 - a1}; NGF: c P e^{-a1}),
//               K_f = P_f times the harmonic mean of the two cells' K/P (the exact mean for a 1D
//               flux; K/P stays smooth where P falls to zero at the free surface)
//   kinematic   ln |gamma_dot| - ln sqrt(P) - a1 = 0              (gradient law only)
//   non-local   nu L[a1] - (1 - mu/mu(e^{a1}))                     (gradient)
//               A^2 L[a1] - |mu - mu_s| (1 - g_loc(mu, P) e^{-a1}), mu = |gamma_dot| e^{-a1}   (NGF)
// with L[a] = Laplacian(e^a)/e^a = sum_f w_f expm1(a_nb - a)/(h_f V): only differences of a, so a
// creep that spans hundreds of decades stays well scaled. |gamma_dot|^2 = c^2 (mean over the two
// x faces of (dv/dn)^2 + the same over the z faces): a checkerboard in v cannot hide from it;
// under NGF the free surface (P = 0) is no zero of the shear rate (docs/numerics.md#coupled-flows).
#include <cmath>
#include <type_traits>
#include <variant>

#include "dual.hpp"
#include "nlrheo/scene/flow2d.hpp"

namespace nlrheo::flow2d {

/// Stencil slots: the cell and its west, east, south, north neighbours.
enum Slot { C = 0, W = 1, E = 2, S = 3, N = 4 };
inline constexpr int kSlots = 5;

/// The unknowns on the stencil of one cell; `present[k]` is false beyond the grid.
template <class T>
struct Stencil {
  T a0[kSlots], a1[kSlots], a2[kSlots];
  bool present[kSlots] = {true, false, false, false, false};
};

/// What one cell's evaluation also yields (outputs and balances).
template <class T>
struct CellState {
  T gamma_dot2;       ///< |gamma_dot|^2
  T mu;               ///< |tau|/P
  T law_ratio = 1.0;  ///< gradient law: 1 - nu Laplacian(I)/I, the mu/mu(I) it asks for (< 0: none)
  T flux[4];          ///< tau . n on faces W, E, S, N
  double weight[4];   ///< the momentum weights w_f of those faces
};

template <class T>
T mu_at_log(const FrictionLaw& law, const T& s) {
  const MuEval e = std::visit([&](const auto& l) { return l.at_log(ad::value(s)); }, law);
  if constexpr (std::is_same_v<T, double>) return e.mu;
  else return ad::chain(s, e.mu, e.I_dmu_dI);
}

// I_loc(mu) with its derivative (0 below yield), for "local" walls.
template <class T>
T I_loc_at(const FrictionLaw& law, const T& m) {
  const double mv = ad::value(m);
  double f = 0, df = 0;
  if (const auto* p = std::get_if<PowerLaw>(&law)) {
    if (mv > p->mu_c) f = std::pow((mv - p->mu_c) / p->b, 1 / p->alpha), df = f / (p->alpha * (mv - p->mu_c));
  } else if (const auto* j = std::get_if<JopLaw>(&law)) {
    const double top = std::min(mv, j->mu_2 - 1e-12 * j->mu_2);
    if (top > j->mu_s)
      f = j->I_0 * (top - j->mu_s) / (j->mu_2 - top),
      df = j->I_0 * (j->mu_2 - j->mu_s) / std::pow(j->mu_2 - top, 2);
  }
  if constexpr (std::is_same_v<T, double>) return f;
  else return ad::chain(m, f, df);
}

// The logistic map v = Omega sigma(phi), sigma(x) = (1 + tanh x)/2 = 1/(1 + e^{-2x}), evaluated
// without overflow on either side.
template <class T>
T sigma(const T& x) {
  using std::exp;
  return x >= 0.0 ? 1.0 / (1.0 + exp(-2.0 * x)) : exp(2.0 * x) / (1.0 + exp(2.0 * x));
}

/// v of the velocity variable.
template <class T>
T velocity_of(const FlowScene& s, const T& a) {
  return s.logistic_velocity ? s.Omega * sigma(a) : a;
}

/// v(a) - v(b), to full relative precision also when both are close to Omega:
/// sigma(a) - sigma(b) = sinh(a - b) / (2 cosh a cosh b).
template <class T>
T velocity_difference(const FlowScene& s, const T& a, const T& b) {
  using std::exp, std::fabs, std::sinh;
  if (!s.logistic_velocity) return a - b;
  return s.Omega * 2.0 * sinh(a - b) * exp(-fabs(a) - fabs(b)) /
         ((1.0 + exp(-2.0 * fabs(a))) * (1.0 + exp(-2.0 * fabs(b))));
}

/// wall value - v(a): 1 - sigma(a) = sigma(-a) keeps the precision next to a wall at Omega.
template <class T>
T wall_difference(const FlowScene& s, double wall, const T& a) {
  if (!s.logistic_velocity) return wall - a;
  if (wall == s.Omega) return s.Omega * sigma(-a);
  if (wall == 0) return -s.Omega * sigma(a);
  return wall - s.Omega * sigma(a);
}

/// The metric c (gamma_dot = c grad v) at cell column i: r in the split bottom, 1 in the channel.
inline double metric(const FlowScene& s, int i) { return s.polar ? s.x[i] : 1.0; }

/// The residual rows of cell (i, j) into R[0 .. dof). `state` (optional) receives its fluxes.
template <class T>
void cell_residual(const FlowScene& s, int i, int j, const Stencil<T>& u, T* R,
                   CellState<T>* state = nullptr) {
  using std::exp, std::expm1, std::log, std::sqrt, std::fabs;
  const bool ngf = s.rheology.is_ngf();
  const int ni[kSlots] = {i, i - 1, i + 1, i, i};
  const int nj[kSlots] = {j, j, j, j - 1, j + 1};
  const FlowSide side_of[4] = {FlowSide::Left, FlowSide::Right, FlowSide::Bottom, FlowSide::Top};
  T flux[4];
  const double P_c = s.P[s.index(i, j)];

  // K = tau/|grad v| per present cell of the stencil.
  T K[kSlots];
  for (int k = 0; k < kSlots; ++k) {
    if (!u.present[k]) continue;
    const double c = metric(s, ni[k]), P = s.P[s.index(ni[k], nj[k])];
    K[k] = ngf ? c * P * exp(-u.a1[k]) : c * sqrt(P) * exp(u.a2[k] - u.a1[k]);
  }

  // Face geometry: momentum weights (torque arms r^2 in the split bottom) and Laplacian weights.
  const double r_w = s.x0 + i * s.h_x, r_e = r_w + s.h_x, r_c = s.x[i];
  double wM[4], wL[4], hf[4] = {s.h_x, s.h_x, s.h_z, s.h_z};
  if (s.polar) {
    wM[0] = r_w * r_w * s.h_z, wM[1] = r_e * r_e * s.h_z;
    wM[2] = wM[3] = (r_e * r_e * r_e - r_w * r_w * r_w) / 3;
    wL[0] = r_w * s.h_z, wL[1] = r_e * s.h_z, wL[2] = wL[3] = r_c * s.h_x;
  } else {
    wM[0] = wM[1] = wL[0] = wL[1] = s.h_z;
    wM[2] = wM[3] = wL[2] = wL[3] = s.h_x;
  }
  const double V_L = (s.polar ? r_c : 1.0) * s.h_x * s.h_z;

  // Velocity differences across the faces: to the neighbour (distance h) or to a no-slip wall
  // (distance h/2); none through a free face.
  T diff[4];
  const VelocityWall* kind[4];
  for (int f = 0; f < 4; ++f) {
    const int k = f + 1;
    kind[f] = nullptr;  // interior
    if (u.present[k]) {
      diff[f] = velocity_difference(s, u.a0[k], u.a0[C]);
      continue;
    }
    kind[f] = &s.wall(side_of[f]).velocity;
    const double vw = f == 2 ? s.bottom_velocity[i] : (f == 0 ? s.left_velocity : s.right_velocity);
    diff[f] = *kind[f] == VelocityWall::Fixed ? wall_difference(s, vw, u.a0[C]) : T(0.0);
  }
  const double P_face[4] = {P_c, P_c, P_c + 0.5 * s.h_z * s.P_slope,
                            std::max(0.0, P_c - 0.5 * s.h_z * s.P_slope)};
  // The free surface is stress free because P = 0 there, not because the shear rate vanishes:
  // under NGF |gamma_dot| = g mu stays smooth up to it (g has a neumann condition there), so the
  // top cell takes its lower face's z derivative for the surface's instead of a zero, which made
  // the whole first-order error and put the top cell's mu 27-29 % low (docs/numerics.md
  // #coupled-flows). The gradient law keeps the zero: its |gamma_dot| = I sqrt(P) does vanish
  // there, and the consistent treatment (in I) measured second order but lost the solve at
  // corners of the surface with a sidewall (same place).
  const bool ngf_free_surface = ngf && kind[3] && *kind[3] == VelocityWall::Free && s.P_slope > 0;

  // Each direction's derivative of v at the cell centre, squared: the mean of the two face
  // derivatives squared (a checkerboard in v cannot hide from it). Next to a no-flow wall (I or
  // g = 0 imposed) the derivative at the centre of the parabola through the wall, the cell and
  // the neighbour beyond, (diff_beyond - 4 diff_wall)/(3 h): the velocity is quadratic there
  // (no shear at the wall itself), which a difference over the half cell would put there; the
  // wall's stress is then the cell's P mu grad v/|grad v| at the wall's pressure, since
  // K = P mu/|gamma_dot| grows without bound toward such a wall. Elsewhere the velocity is
  // linear next to a wall, and the half-cell difference with the cell's K is used (measured:
  // the stress-vector form at every wall leaves the split bottom's Newton without a basin).
  T dvdn[4], G2[2];
  T wall_normal_derivative[4];  // the derivative at the centre toward each no-flow wall
  bool stress_vector_wall[4] = {false, false, false, false};
  for (int d = 0; d < 2; ++d) {
    const int a = 2 * d, b = a + 1;
    const double h = hf[a];
    for (int f : {a, b})
      dvdn[f] =
          kind[f] == nullptr ? diff[f] / h : (*kind[f] == VelocityWall::Fixed ? diff[f] / (0.5 * h) : T(0.0));
    auto no_flow = [&](int f) {
      const FieldWall& fw = s.wall(side_of[f]).field;
      return kind[f] && *kind[f] == VelocityWall::Fixed && fw.type == FieldWall::Type::Dirichlet &&
             fw.value == 0;
    };
    const bool wall_a = no_flow(a), wall_b = no_flow(b);
    if (wall_a != wall_b && !(wall_a ? kind[b] : kind[a])) {
      const int w = wall_a ? a : b, o = wall_a ? b : a;
      const T toward_other = (diff[o] - 4.0 * diff[w]) / (3.0 * h);
      wall_normal_derivative[w] = -toward_other;
      stress_vector_wall[w] = true;
      G2[d] = toward_other * toward_other;
    } else {
      const T& db = d == 1 && ngf_free_surface ? dvdn[a] : dvdn[b];
      G2[d] = 0.5 * (dvdn[a] * dvdn[a] + db * db);
    }
  }
  // Friction walls: the derivative that carries the sliding stress through the cell's K.
  const T v_c = velocity_of(s, u.a0[C]);
  const double eps = 1e-9 * s.velocity_scale;  // Coulomb's sign smoothed over 1e-9 of the velocity scale
  for (int f = 0; f < 4; ++f)
    if (kind[f] && *kind[f] == VelocityWall::Friction) {
      flux[f] = -s.mu_w * P_face[f] * v_c / sqrt(v_c * v_c + eps * eps);
      const int d = f / 2, o = f ^ 1;
      dvdn[f] = flux[f] / K[C];
      G2[d] = 0.5 * (dvdn[f] * dvdn[f] + dvdn[o] * dvdn[o]);
    }
  const double cc = metric(s, i);
  const T gamma_dot2 = cc * cc * (G2[0] + G2[1]);

  // The stress ratio: an unknown of the gradient law, |gamma_dot|/g under NGF.
  const T mu = ngf ? sqrt(gamma_dot2) * exp(-u.a1[C]) : exp(u.a2[C]);

  // Stress through each face: K_f times the face derivative inside and at a no-slip wall; the
  // cell's stress vector at a no-flow wall (above).
  for (int f = 0; f < 4; ++f) {
    if (kind[f] == nullptr) {
      // P at the face times the harmonic mean of K/P = c mu/|gamma_dot| (c/g under NGF): K/P is
      // smooth where P itself falls to zero (the free surface), so the face keeps its exact
      // pressure instead of a mean over two cells whose pressures differ threefold at the top.
      const double Pk = s.P[s.index(ni[f + 1], nj[f + 1])];
      const T kc = K[C] / P_c, kk = K[f + 1] / Pk;
      flux[f] = P_face[f] * 2.0 * kc * kk / (kc + kk) * dvdn[f];
    } else if (*kind[f] == VelocityWall::Free) flux[f] = 0.0;
    else if (stress_vector_wall[f])
      flux[f] = cc * P_face[f] * mu * wall_normal_derivative[f] / sqrt(gamma_dot2);
    else if (*kind[f] == VelocityWall::Fixed) flux[f] = K[C] / P_c * P_face[f] * dvdn[f];
  }

  // Momentum (torque) balance, relative to the cell's stress scale.
  const double mu_ref = critical_friction(s.rheology.law);
  T balance = s.body_force * s.h_x * s.h_z;
  double w_sum = 0;
  for (int f = 0; f < 4; ++f) balance = balance + wM[f] * flux[f], w_sum += wM[f];
  R[0] = balance / (P_c * mu_ref * w_sum);

  // L[a1] = Laplacian(e^a1)/e^a1 with the field's wall conditions.
  T L = 0.0;
  for (int f = 0; f < 4; ++f) {
    const int k = f + 1;
    if (u.present[k]) {
      L = L + wL[f] * expm1(u.a1[k] - u.a1[C]) / hf[f];
      continue;
    }
    const FieldWall& fw = s.wall(side_of[f]).field;
    if (fw.type == FieldWall::Type::Neumann || wL[f] == 0) continue;
    T wall_value = fw.value;
    if (fw.type == FieldWall::Type::Local)
      wall_value =
          ngf ? (mu > s.rheology.ngf.mu_s ? sqrt(P_c) * (mu - s.rheology.ngf.mu_s) / (s.rheology.ngf.b * mu)
                                          : T(0.0))
              : I_loc_at(s.rheology.law, mu);
    L = L + wL[f] * (wall_value * exp(-u.a1[C]) - 1.0) / (0.5 * hf[f]);
  }
  L = L / V_L;

  if (ngf) {
    const NgfParams& g = s.rheology.ngf;
    const T excess = mu - g.mu_s;
    // |mu - mu_s| (1 - g_loc/g) with g_loc = sqrt(P) (mu - mu_s)/(b mu) above mu_s.
    // |mu - mu_s| smoothed as sqrt((mu - mu_s)^2 + delta^2), delta = (A / 1000 d)^2: the
    // cooperativity length capped at 1000 d, as Henann & Kamrin cap it. The kink of |mu - mu_s|
    // let Newton cycle at max |R| ~ 1e-3 where the stress ratio crosses mu_s (measured:
    // docs/numerics.md#coupled-flows); the solution moves by ~1e-10.
    const double delta = g.A * g.A * 1e-6;
    T source = sqrt(excess * excess + delta * delta);
    if (excess > 0.0) source = source - excess * excess * sqrt(P_c) / (g.b * mu) * exp(-u.a1[C]);
    R[1] = g.A * g.A * L - source;
  } else {
    R[1] = 0.5 * log(gamma_dot2) - 0.5 * std::log(P_c) - u.a1[C];
    R[2] = s.rheology.nu * L - (1.0 - mu / mu_at_log(s.rheology.law, u.a1[C]));
  }
  if (state) {
    state->gamma_dot2 = gamma_dot2;
    state->mu = mu;
    if (!ngf) state->law_ratio = 1.0 - s.rheology.nu * L;
    for (int f = 0; f < 4; ++f) state->flux[f] = flux[f], state->weight[f] = wM[f];
  }
}

/// The stencil of cell (i, j) from `get(i, j, field)`; with T a Dual, the unknown `field` of
/// slot k is seeded as partial k dof + field.
template <class T, class Get>
Stencil<T> load_stencil(const FlowScene& s, const Get& get, int i, int j) {
  const int ni[kSlots] = {i, i - 1, i + 1, i, i};
  const int nj[kSlots] = {j, j, j, j - 1, j + 1};
  const int dof = s.dof();
  Stencil<T> u;
  for (int k = 0; k < kSlots; ++k) {
    u.present[k] = ni[k] >= 0 && ni[k] < s.n_x && nj[k] >= 0 && nj[k] < s.n_z;
    if (!u.present[k]) continue;
    T* fields[3] = {&u.a0[k], &u.a1[k], &u.a2[k]};
    for (int f = 0; f < dof; ++f) {
      const double v = get(ni[k], nj[k], f);
      if constexpr (std::is_same_v<T, double>) *fields[f] = v;
      else *fields[f] = T::variable(v, k * dof + f);
    }
  }
  return u;
}

}  // namespace nlrheo::flow2d
