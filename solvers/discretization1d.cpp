#include "nlrheo/solvers/discretization1d.hpp"

#include <cmath>

namespace nlrheo {

namespace {

/// g = 1 - mu_a/mu(e^s) and dg/ds = mu_a (I dmu/dI)/mu^2: both bounded for every s.
struct GEval {
  double g, dg;
};

template <class Law>
class LawDiscretization final : public Discretization1D {
 public:
  LawDiscretization(const Law& law, double nu, const StressField1D& f, Scheme scheme,
                    DiscreteBoundary bottom, DiscreteBoundary top)
      : law_(law), mu_a_(f.mu_a), compact_(scheme == Scheme::Compact4), bottom_(bottom), top_(top) {
    n_ = f.mu_a.size();
    h_ = f.h;
    c_ = h_ * h_ / nu;
    rate_ = nu / (h_ * h_);
  }

  void residual(const double* s, double* R, std::size_t first, std::size_t last) const override {
    for (std::size_t i = first; i < last; ++i) {
      if (const DiscreteBoundary* bc = dirichlet_at(i)) {
        R[i] = bc->s_value - s[i];
        continue;
      }
      const bool mirror_lo = (i == 0), mirror_hi = (i + 1 == n_);
      const std::size_t ip = mirror_hi ? i - 1 : i + 1;  // a Neumann wall mirrors its neighbour
      const std::size_t im = mirror_lo ? i + 1 : i - 1;
      const double a = s[ip] - s[i], b = s[im] - s[i];
      const double g0 = eval(i, s[i]).g;
      double source;
      if (compact_) {
        source = (c_ / 12) * (std::exp(a) * eval(ip, s[ip]).g + 10 * g0 + std::exp(b) * eval(im, s[im]).g);
      } else {
        source = c_ * g0;
      }
      R[i] = std::expm1(a) + std::expm1(b) - source;
    }
  }

  void jacobian(const double* s, Tridiagonal& J, std::size_t first, std::size_t last) const override {
    for (std::size_t i = first; i < last; ++i) {
      J.lower[i] = J.upper[i] = 0;
      if (dirichlet_at(i)) {
        J.diag[i] = -1;
        continue;
      }
      const bool mirror_lo = (i == 0), mirror_hi = (i + 1 == n_);
      const std::size_t ip = mirror_hi ? i - 1 : i + 1;
      const std::size_t im = mirror_lo ? i + 1 : i - 1;
      const double ea = std::exp(s[ip] - s[i]), eb = std::exp(s[im] - s[i]);
      const GEval G0 = eval(i, s[i]);
      double d_ip, d_im, d_i;
      if (compact_) {
        const GEval Gp = eval(ip, s[ip]), Gm = eval(im, s[im]);
        const double k = c_ / 12;
        d_ip = ea - k * ea * (Gp.g + Gp.dg);
        d_im = eb - k * eb * (Gm.g + Gm.dg);
        d_i = -ea - eb - k * (-ea * Gp.g + 10 * G0.dg - eb * Gm.g);
      } else {
        d_ip = ea;
        d_im = eb;
        d_i = -ea - eb - c_ * G0.dg;
      }
      J.diag[i] = d_i;
      // A mirrored ghost is the same unknown as the neighbour: its derivative adds there.
      if (mirror_lo) J.upper[i] = d_ip + d_im;
      else if (mirror_hi) J.lower[i] = d_ip + d_im;
      else J.upper[i] = d_ip, J.lower[i] = d_im;
    }
  }

 private:
  const DiscreteBoundary* dirichlet_at(std::size_t i) const {
    if (i == 0 && !bottom_.neumann) return &bottom_;
    if (i + 1 == n_ && !top_.neumann) return &top_;
    return nullptr;
  }

  GEval eval(std::size_t j, double s) const {
    const MuEval m = law_.at_log(s);
    const double q = mu_a_[j] / m.mu;
    return {1.0 - q, q * m.I_dmu_dI / m.mu};
  }

  Law law_;
  std::vector<double> mu_a_;
  bool compact_;
  DiscreteBoundary bottom_, top_;
  double c_ = 0;
};

}  // namespace

std::unique_ptr<Discretization1D> make_discretization(const Rheology& r, const StressField1D& f, Scheme scheme,
                                                      DiscreteBoundary bottom, DiscreteBoundary top) {
  return std::visit(
      [&](const auto& law) -> std::unique_ptr<Discretization1D> {
        using Law = std::decay_t<decltype(law)>;
        return std::make_unique<LawDiscretization<Law>>(law, r.nu, f, scheme, bottom, top);
      },
      r.law);
}

DiscreteBoundary discrete_boundary(const Rheology& r, const BoundaryCondition& bc, double Y_wall) {
  switch (bc.type) {
    case BoundaryType::Neumann: return {true, 0};
    case BoundaryType::Dirichlet: return {false, std::log(bc.I)};
    case BoundaryType::Local: return {false, std::log(I_loc_of(r.law, Y_wall * critical_friction(r.law)))};
  }
  return {};
}

}  // namespace nlrheo
