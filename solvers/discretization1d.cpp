#include "nlrheo/solvers/discretization1d.hpp"

#include <cmath>
#include <limits>

#include "nlrheo/core/error.hpp"

namespace nlrheo {

namespace {

/// g = 1 - mu_a/mu(e^s) and dg/ds = mu_a (I dmu/dI)/mu^2: both bounded for every s.
struct GEval {
  double g, dg;
};

template <class Law>
class LawDiscretization final : public Discretization1D {
 public:
  LawDiscretization(const Law& law, double nu, const StressField1D& f, Scheme scheme, DiscreteBoundary bottom,
                    DiscreteBoundary top)
      : law_(law),
        mu_a_(f.mu_a),
        compact_(scheme == Scheme::Compact4 || scheme == Scheme::Compact6),
        bottom_(bottom),
        top_(top) {
    sixth_ = scheme == Scheme::Compact6;
    n_ = f.mu_a.size();
    h_ = f.h;
    c_ = h_ * h_ / nu;
    rate_ = nu / (h_ * h_);
    g_.resize(n_);
    // NaN keys: nothing cached yet (NaN equals nothing, not even an s that is NaN).
    g_s_.assign(n_, std::numeric_limits<double>::quiet_NaN());
    if (compact_) rows_.assign(n_, RowExp{std::numeric_limits<double>::quiet_NaN(), 0, 0, 0});
    no_flow_lo_ = bottom.no_flow;
    no_flow_hi_ = top.no_flow;
    if (!f.r.empty()) {
      // Polar weights r_{i+-1/2}/r_i; at a wall the ghost's half-point mirrors the inner one.
      wp_.resize(n_), wm_.resize(n_);
      for (std::size_t i = 0; i < n_; ++i) {
        wp_[i] = (f.r[i] + 0.5 * h_) / f.r[i];
        wm_[i] = (f.r[i] - 0.5 * h_) / f.r[i];
      }
    }
  }

  void residual(const double* s, double* R, std::size_t first, std::size_t last) const override {
    // The law is evaluated once per node (rows share their neighbours' g in compact4).
    const std::size_t lo = first > 0 ? first - 1 : 0, hi = std::min(last + 1, n_);
    fill_g(s, lo, hi);
    for (std::size_t i = first; i < last; ++i) {
      if (const DiscreteBoundary* bc = dirichlet_at(i)) {
        R[i] = (bc->no_flow ? 0.0 : bc->s_value) - s[i];
        continue;
      }
      const Stencil st = stencil(i);
      const double a = s[st.ip] - s[i], b = s[st.im] - s[i];
      // e^b is I_{i-1}/I_i: exactly 0 next to a no-flow wall.
      const double g0 = g_[i].g;
      double source;
      const double ta = st.zero_p ? -1.0 : std::expm1(a), tb = st.zero_m ? -1.0 : std::expm1(b);
      if (compact_) {
        // compact6 takes e^a = 1 + expm1(a) (within an ulp, one exponential less per neighbour);
        // compact4 keeps its separate exp, so its results stay bit-identical to before compact6.
        const double ea = st.zero_p ? 0.0 : (sixth_ ? 1.0 + ta : std::exp(a));
        const double eb = st.zero_m ? 0.0 : (sixth_ ? 1.0 + tb : std::exp(b));
        rows_[i] = {a, b, ea, eb};  // for a Jacobian at the same point
        source = (c_ / 12) *
                 ((st.zero_p ? 0.0 : ea * g_[st.ip].g) + 10 * g0 + (st.zero_m ? 0.0 : eb * g_[st.im].g));
      } else {
        source = c_ * g0;
      }
      R[i] = weight_p(i) * ta + weight_m(i) * tb - source;
      if (!tau_.empty()) R[i] += tau_[i];
    }
  }

  void jacobian(const double* s, Tridiagonal& J, std::size_t first, std::size_t last) const override {
    fill_g(s, first > 0 ? first - 1 : 0, std::min(last + 1, n_));
    for (std::size_t i = first; i < last; ++i) {
      J.lower[i] = J.upper[i] = 0;
      if (dirichlet_at(i)) {
        J.diag[i] = -1;
        continue;
      }
      const Stencil st = stencil(i);
      const double a = s[st.ip] - s[i], b = s[st.im] - s[i];
      double ea, eb;
      if (compact_ && rows_[i].a == a && rows_[i].b == b) {
        ea = rows_[i].ea, eb = rows_[i].eb;  // the residual's, at the same differences
      } else {
        ea = st.zero_p ? 0.0 : std::exp(a);
        eb = st.zero_m ? 0.0 : std::exp(b);
      }
      const double wp = weight_p(i), wm = weight_m(i);
      const GEval G0 = g_[i];
      double d_ip, d_im, d_i;
      if (compact_) {
        const GEval Gp = st.zero_p ? GEval{0, 0} : g_[st.ip];
        const GEval Gm = st.zero_m ? GEval{0, 0} : g_[st.im];
        const double k = c_ / 12;
        d_ip = wp * ea - k * ea * (Gp.g + Gp.dg);
        d_im = wm * eb - k * eb * (Gm.g + Gm.dg);
        d_i = -wp * ea - wm * eb - k * (-ea * Gp.g + 10 * G0.dg - eb * Gm.g);
      } else {
        d_ip = wp * ea;
        d_im = wm * eb;
        d_i = -wp * ea - wm * eb - c_ * G0.dg;
      }
      J.diag[i] = d_i;
      // A mirrored ghost is the same unknown as the neighbour: its derivative adds there.
      if (st.mirror_lo) J.upper[i] = d_ip + d_im;
      else if (st.mirror_hi) J.lower[i] = d_ip + d_im;
      else J.upper[i] = d_ip, J.lower[i] = d_im;
    }
  }

  void stress_derivative(const double* s, double* dR) const override {
    // mu_a -> lambda mu_a: dg/dln(lambda) = -mu_a/mu = g - 1.
    for (std::size_t i = 0; i < n_; ++i) {
      if (const DiscreteBoundary* bc = dirichlet_at(i)) {
        dR[i] = bc->ds_dlnstress;
        continue;
      }
      const Stencil st = stencil(i);
      const double dg0 = eval(i, s[i]).g - 1;
      if (compact_) {
        const double ep = st.zero_p ? 0.0 : std::exp(s[st.ip] - s[i]) * (eval(st.ip, s[st.ip]).g - 1);
        const double em = st.zero_m ? 0.0 : std::exp(s[st.im] - s[i]) * (eval(st.im, s[st.im]).g - 1);
        dR[i] = -(c_ / 12) * (ep + 10 * dg0 + em);
      } else {
        dR[i] = -c_ * dg0;
      }
    }
    if (!tau_.empty()) {
      // tau_i = (c/240) sum_k w_k e^{s_k - s_i} g_k, and dg/dln(lambda) = g - 1.
      for (std::size_t i = 0; i < n_; ++i) {
        if (dirichlet_at(i)) continue;
        dR[i] += correction_row(s, i, [&](std::size_t k) { return eval(k, s[k]).g - 1; });
      }
    }
  }

  void defect_correction(const double* s, double* tau) const override {
    if (!sixth_) {
      std::fill(tau, tau + n_, 0.0);
      return;
    }
    if (n_ < 7) throw NumericalError("compact6 needs grid.n >= 7");
    fill_g(s, 0, n_);
    for (std::size_t i = 0; i < n_; ++i) {
      if (dirichlet_at(i)) {
        tau[i] = 0;
      } else if (i >= 2 && i + 3 <= n_) {
        // Centred row: F_k / I_i from neighbour ratios, e^{s_{i+2} - s_i} = e^{a_i} e^{a_{i+1}},
        // taken from the residual's exponentials when it was evaluated at this s.
        const double ep1 = up(s, i), ep2 = ep1 * up(s, i + 1);
        const double em1 = down(s, i), em2 = em1 * down(s, i - 1);
        const auto F = [&](std::size_t k, double e) {
          return ((k == 0 && no_flow_lo_) || (k + 1 == n_ && no_flow_hi_)) ? 0.0 : e * g_[k].g;
        };
        tau[i] = (c_ / 240) *
                 (F(i - 2, em2) - 4 * F(i - 1, em1) + 6 * g_[i].g - 4 * F(i + 1, ep1) + F(i + 2, ep2));
      } else {
        tau[i] = correction_row(s, i, [&](std::size_t k) { return g_[k].g; });
      }
    }
  }

 private:
  struct Stencil {
    std::size_t ip, im;
    bool mirror_lo, mirror_hi, zero_p, zero_m;
  };
  Stencil stencil(std::size_t i) const {
    Stencil st{};
    st.mirror_lo = (i == 0);
    st.mirror_hi = (i + 1 == n_);
    st.ip = st.mirror_hi ? i - 1 : i + 1;  // a Neumann wall mirrors its neighbour
    st.im = st.mirror_lo ? i + 1 : i - 1;
    st.zero_m = (i == 1 && no_flow_lo_);
    st.zero_p = (i + 2 == n_ && no_flow_hi_);
    return st;
  }
  // A mirrored ghost keeps its own half-point radius: the wall row is (r_{+1/2} + r_{-1/2})/r_0 = 2
  // times the one-sided difference, as in the planar case.
  double weight_p(std::size_t i) const { return wp_.empty() ? 1.0 : wp_[i]; }
  double weight_m(std::size_t i) const { return wm_.empty() ? 1.0 : wm_[i]; }

  // e^{s_{j+1} - s_j} and e^{s_{j-1} - s_j}: row j's cached exponentials when the last residual
  // was at these differences (an interior row), else computed.
  double up(const double* s, std::size_t j) const {
    const double a = s[j + 1] - s[j];
    return (compact_ && j > 0 && j + 1 < n_ && !dirichlet_at(j) && rows_[j].a == a && !stencil(j).zero_p)
               ? rows_[j].ea
               : std::exp(a);
  }
  double down(const double* s, std::size_t j) const {
    const double b = s[j - 1] - s[j];
    return (compact_ && j > 0 && j + 1 < n_ && !dirichlet_at(j) && rows_[j].b == b && !stencil(j).zero_m)
               ? rows_[j].eb
               : std::exp(b);
  }

  // (c/240) sum_k w_k e^{s_k - s_i} G(k): the fourth difference of F = I G / nu at row i, over I_i
  // (see the header: centred, one-sided next to a Dirichlet wall, mirrored at a Neumann wall).
  template <class G>
  double correction_row(const double* s, std::size_t i, G&& G_at) const {
    static constexpr double kCentred[5] = {1, -4, 6, -4, 1};
    static constexpr double kOneSided[6] = {2, -9, 16, -14, 6, -1};  // at node 1 of nodes 0..5
    // F_k / (nu I_i): exactly 0 at a no-flow wall (I = 0 there).
    auto term = [&](std::size_t k) {
      if ((k == 0 && no_flow_lo_) || (k + 1 == n_ && no_flow_hi_)) return 0.0;
      return k == i ? G_at(k) : std::exp(s[k] - s[i]) * G_at(k);
    };
    const long last = static_cast<long>(n_) - 1, li = static_cast<long>(i);
    double sum = 0;
    if (li >= 2 && li + 2 <= last) {
      for (int k = 0; k < 5; ++k) sum += kCentred[k] * term(i + k - 2);
    } else if (li < 2 && !bottom_.neumann) {  // row 1 (row 0 is a Dirichlet row)
      for (int k = 0; k < 6; ++k) sum += kOneSided[k] * term(static_cast<std::size_t>(k));
    } else if (li + 2 > last && !top_.neumann) {  // row n-2
      for (int k = 0; k < 6; ++k) sum += kOneSided[k] * term(static_cast<std::size_t>(last - k));
    } else {
      // Neumann wall: the ghost nodes mirror the inner ones.
      for (int k = 0; k < 5; ++k) {
        long j = li + k - 2;
        if (j < 0) j = -j;
        if (j > last) j = 2 * last - j;
        sum += kCentred[k] * term(static_cast<std::size_t>(j));
      }
    }
    return (c_ / 240) * sum;
  }

  const DiscreteBoundary* dirichlet_at(std::size_t i) const {
    if (i == 0 && !bottom_.neumann) return &bottom_;
    if (i + 1 == n_ && !top_.neumann) return &top_;
    return nullptr;
  }

  // g and dg/ds at nodes [lo, hi) into the scratch array (one law evaluation per node; the
  // scratch makes an evaluation not reentrant, which no caller needs). A node whose s is the
  // one of the last evaluation keeps its values: Newton's Jacobian comes at the point of the
  // last residual, and the values are exactly those a new evaluation would give.
  void fill_g(const double* s, std::size_t lo, std::size_t hi) const {
    for (std::size_t j = lo; j < hi; ++j) {
      if (g_s_[j] == s[j]) continue;
      g_[j] = eval(j, s[j]);
      g_s_[j] = s[j];
    }
  }

  GEval eval(std::size_t j, double s) const {
    const MuEval m = law_.at_log(s);
    const double q = mu_a_[j] / m.mu;
    return {1.0 - q, q * m.I_dmu_dI / m.mu};
  }

  Law law_;
  std::vector<double> mu_a_;
  std::vector<double> wp_, wm_;      // polar weights; empty when planar
  mutable std::vector<GEval> g_;     // scratch: g, dg/ds per node
  mutable std::vector<double> g_s_;  // the s each g_ was evaluated at
  struct RowExp {
    double a, b, ea, eb;  // compact4: a row's differences and their exponentials, from the residual
  };
  mutable std::vector<RowExp> rows_;
  bool compact_;
  DiscreteBoundary bottom_, top_;
  double c_ = 0;
};

}  // namespace

std::unique_ptr<Discretization1D> make_discretization(const Rheology& r, const StressField1D& f,
                                                      Scheme scheme, DiscreteBoundary bottom,
                                                      DiscreteBoundary top) {
  return std::visit(
      [&](const auto& law) -> std::unique_ptr<Discretization1D> {
        using Law = std::decay_t<decltype(law)>;
        return std::make_unique<LawDiscretization<Law>>(law, r.nu, f, scheme, bottom, top);
      },
      r.law);
}

DiscreteBoundary discrete_boundary(const Rheology& r, const BoundaryCondition& bc, double Y_wall) {
  DiscreteBoundary d;
  switch (bc.type) {
    case BoundaryType::Neumann: d.neumann = true; break;
    case BoundaryType::Dirichlet:
      if (bc.I == 0) d.no_flow = true;
      else d.s_value = std::log(bc.I);
      break;
    case BoundaryType::Local: {
      const double mu = Y_wall * critical_friction(r.law);
      const double I = I_loc_of(r.law, mu);
      d.s_value = std::log(I);
      const double log_factor = std::log(bc.factor);
      // d ln I_loc / d ln mu = mu / (I dmu/dI) at I_loc.
      const MuEval e = std::visit([&](const auto& l) { return l.at_log(d.s_value); }, r.law);
      d.ds_dlnstress = mu / e.I_dmu_dI;
      d.s_value += log_factor;
      break;
    }
  }
  return d;
}

}  // namespace nlrheo
