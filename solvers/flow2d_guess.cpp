// The coupled flow's initial guess and its serial full-grid residual (tests, diagnostics).
#include <algorithm>
#include <cmath>

#include "flow2d_residual.hpp"
#include "nlrheo/solvers/flow2d.hpp"

namespace nlrheo {

namespace {

// ln I (or ln g) and mu of every cell made consistent with the guessed velocity: I from the
// discrete shear rate, mu from the local law at that I (the non-local rows start unbalanced).
void complete_guess(const FlowScene& s, std::vector<double>& x, double mu_start) {
  const int dof = s.dof();
  auto get = [&](int i, int j, int k) { return x[s.index(i, j) * dof + k]; };
  std::vector<double> a1(s.cells()), a2(s.cells());
  for (int pass = 0; pass < 2; ++pass) {  // twice: friction walls read K from the first pass
    for (int j = 0; j < s.n_z; ++j)
      for (int i = 0; i < s.n_x; ++i) {
        const std::size_t c = s.index(i, j);
        const auto u = flow2d::load_stencil<double>(s, get, i, j);
        double R[3];
        flow2d::CellState<double> st;
        flow2d::cell_residual(s, i, j, u, R, &st);
        const double gd = std::max(std::sqrt(st.gamma_dot2), 1e-12 * s.velocity_scale);
        const double I = gd / std::sqrt(s.P[c]);
        const double mu = std::max(mu_of(s.rheology.law, I), mu_start);
        a1[c] = s.rheology.is_ngf() ? std::log(gd / mu) : std::log(I);
        a2[c] = mu;
      }
    for (std::size_t c = 0; c < s.cells(); ++c) {
      x[c * dof + 1] = a1[c];
      if (dof == 3) x[c * dof + 2] = std::log(a2[c]);
    }
  }
  if (dof != 3) return;
  // The gradient law's mu from its non-local row, so that both algebraic rows hold at the start
  // (consistent initial values for the pseudo-time march of the momentum rows).
  std::vector<double> R(dof);
  for (int j = 0; j < s.n_z; ++j)
    for (int i = 0; i < s.n_x; ++i) {
      const std::size_t c = s.index(i, j);
      const auto u = flow2d::load_stencil<double>(s, get, i, j);
      flow2d::cell_residual(s, i, j, u, R.data());
      // R_N = nu L - 1 + mu/mu(I): mu -> mu - mu(I) R_N zeroes it; kept above mu_start, since
      // mu must stay positive.
      const double mu = std::exp(x[c * dof + 2]) - mu_of(s.rheology.law, std::exp(x[c * dof + 1])) * R[2];
      a2[c] = std::log(std::max(mu, mu_start));
    }
  for (std::size_t c = 0; c < s.cells(); ++c) x[c * dof + 2] = a2[c];
}

}  // namespace

std::vector<double> flow2d_initial_guess(const FlowScene& s) {
  const int dof = s.dof();
  std::vector<double> x(s.cells() * dof, 0.0);
  const double mu_c = critical_friction(s.rheology.law);
  for (std::size_t c = 0; c < s.cells(); ++c) {
    x[c * dof + 1] = std::log(1e-3);
    if (dof == 3) x[c * dof + 2] = std::log(mu_c);
  }
  if (s.geometry == FlowGeometry::SplitBottom) {
    // An error-function band from the split point to the surface, centred by Fenistein & van
    // Hecke's law (R_s - r_c)/R_s = (H/R_s)^{5/2} at the surface, widening as z^{2/3}.
    const double shift_top = std::min(0.7, std::pow(s.H / s.R_s, 2.5)) * (s.R_s - s.R_i);
    for (int j = 0; j < s.n_z; ++j)
      for (int i = 0; i < s.n_x; ++i) {
        const double zeta = s.z[j] / s.H;
        double r_c = s.split_radius_on_grid - shift_top * zeta * zeta;
        double width = 1.0 + 0.5 * std::pow(s.z[j], 2.0 / 3.0);
        // An inner cylinder alone drives: a band along it.
        if (!s.disc_drive) r_c = s.R_i + 0.1 * (s.R - s.R_i), width = 0.1 * (s.R - s.R_i);
        // sigma(phi) = (1 + tanh phi)/2 ~ (1 - erf((r - r_c)/W))/2 with tanh(1.128 x) ~ erf(x). (A
        // creep tail decaying at the non-local length instead, e^{-|r - r_c|/sqrt(nu)}, measured
        // no better: the grid sequence's coarse levels settle the tails.)
        x[s.index(i, j) * dof] = -1.128 * (s.x[i] - r_c) / width;
      }
    complete_guess(s, x, 0.5 * mu_c);
  } else {
    // Bagnold's profile at the stress ratio tan(theta), damped toward no-slip sidewalls.
    const double th = s.theta * M_PI / 180;
    double I0 = I_loc_of(s.rheology.law, std::tan(th));
    if (!(I0 > 1e-3)) I0 = 1e-3;
    I0 = std::min(I0, 0.5);
    const double delta = std::max(2.0, 0.3 * s.h);
    // u(z) = integral of I sqrt(P): I = I0, or rising from 0 over sqrt(nu) above a no-flow base.
    const FieldWall& base = s.wall(FlowSide::Bottom).field;
    const bool no_flow_base = base.type == FieldWall::Type::Dirichlet && base.value == 0;
    const double ell = std::sqrt(std::max(s.rheology.nu, 1.0));
    std::vector<double> u_z(s.n_z);
    double u = 0;
    for (int j = 0; j < s.n_z; ++j) {
      const double I = no_flow_base ? I0 * (1 - std::exp(-s.z[j] / ell)) : I0;
      u += I * std::sqrt(s.P[s.index(0, j)]) * (j == 0 ? 0.5 : 1.0) * s.h_z;
      u_z[j] = u;
      u += I * std::sqrt(s.P[s.index(0, j)]) * 0.5 * s.h_z;
    }
    for (int j = 0; j < s.n_z; ++j)
      for (int i = 0; i < s.n_x; ++i) {
        const double damping = 1 - std::exp(-s.x[i] / delta);
        x[s.index(i, j) * dof] =
            u_z[j] *
            (s.wall(FlowSide::Left).velocity == VelocityWall::Friction ? 0.5 + 0.5 * damping : damping);
      }
    complete_guess(s, x, 0.5 * std::tan(th));
  }
  return x;
}

std::vector<double> flow2d_prolong(const FlowScene& coarse, const std::vector<double>& xc,
                                   const FlowScene& fine) {
  // Cubic (4-point Lagrange) in each direction through the coarse cell centres, the stencil
  // shifted inward at the edges. Bilinear is not enough: ln I enters the non-local row through
  // its second differences, and a piecewise-linear ln I has them all at the coarse nodes, an
  // error of order one in that row (measured: the gradient law's Newton then fails on the finer
  // grid whatever the coarse solution).
  const int dof = fine.dof();
  std::vector<double> x(fine.cells() * dof);
  struct Weights {
    int k0;
    double w[4];
  };
  auto weights = [](double t, double t0, double h, int n) {
    Weights r{};
    const double u = (t - t0) / h - 0.5;  // coarse index coordinate
    const int m = std::min(n, 4);
    r.k0 = std::clamp(static_cast<int>(std::floor(u)) - 1, 0, n - m);
    for (int a = 0; a < 4; ++a) r.w[a] = 0;
    for (int a = 0; a < m; ++a) {
      double w = 1;
      for (int b = 0; b < m; ++b)
        if (b != a) w *= (u - (r.k0 + b)) / static_cast<double>(a - b);
      r.w[a] = w;
    }
    return r;
  };
  std::vector<Weights> wx(fine.n_x), wz(fine.n_z);
  for (int i = 0; i < fine.n_x; ++i) wx[i] = weights(fine.x[i], coarse.x0, coarse.h_x, coarse.n_x);
  for (int j = 0; j < fine.n_z; ++j) wz[j] = weights(fine.z[j], 0.0, coarse.h_z, coarse.n_z);
  for (int j = 0; j < fine.n_z; ++j)
    for (int i = 0; i < fine.n_x; ++i)
      for (int k = 0; k < dof; ++k) {
        double v = 0;
        for (int b = 0; b < 4; ++b)
          for (int a = 0; a < 4; ++a) {
            const double w = wx[i].w[a] * wz[j].w[b];
            if (w != 0) v += w * xc[coarse.index(wx[i].k0 + a, wz[j].k0 + b) * dof + k];
          }
        x[fine.index(i, j) * dof + k] = v;
      }
  return x;
}

std::vector<double> flow2d_residual(const FlowScene& s, const std::vector<double>& x) {
  const int dof = s.dof();
  std::vector<double> R(x.size());
  auto get = [&](int i, int j, int k) { return x[s.index(i, j) * dof + k]; };
  for (int j = 0; j < s.n_z; ++j)
    for (int i = 0; i < s.n_x; ++i) {
      const auto u = flow2d::load_stencil<double>(s, get, i, j);
      flow2d::cell_residual(s, i, j, u, &R[s.index(i, j) * dof]);
    }
  return R;
}

namespace {
template <int Npartials>
std::vector<double> dense_jacobian(const FlowScene& s, const std::vector<double>& x) {
  using D = ad::Dual<Npartials>;
  const int dof = s.dof();
  const std::size_t n = x.size();
  std::vector<double> J(n * n, 0.0);
  const int ni[flow2d::kSlots] = {0, -1, 1, 0, 0}, nj[flow2d::kSlots] = {0, 0, 0, -1, 1};
  auto get = [&](int i, int j, int k) { return x[s.index(i, j) * dof + k]; };
  for (int j = 0; j < s.n_z; ++j)
    for (int i = 0; i < s.n_x; ++i) {
      const auto u = flow2d::load_stencil<D>(s, get, i, j);
      D R[3];
      flow2d::cell_residual(s, i, j, u, R);
      for (int r = 0; r < dof; ++r)
        for (int k = 0; k < flow2d::kSlots; ++k) {
          if (!u.present[k]) continue;
          for (int c = 0; c < dof; ++c)
            J[(s.index(i, j) * dof + r) * n + s.index(i + ni[k], j + nj[k]) * dof + c] = R[r].d[k * dof + c];
        }
    }
  return J;
}
}  // namespace

std::vector<double> flow2d_jacobian(const FlowScene& s, const std::vector<double>& x) {
  return s.dof() == 3 ? dense_jacobian<15>(s, x) : dense_jacobian<10>(s, x);
}

}  // namespace nlrheo
