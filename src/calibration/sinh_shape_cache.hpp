#pragma once
// The sinh fit's model evaluations (profile_fit.cpp): S(zeta; q) and dS/dq on fixed heights,
// cached per ln ell. Internal to src/calibration.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace nlrheo::calibration::internal {

/// S_k = sinh(zeta_k/lam)/sinh(1/lam) (lam = e^q) for all points at one q, and on demand
/// dS_k/dq = -a_k cosh(a_k)/sinh(c) + c coth(c) S_k (c = e^-q, a_k = zeta_k c), with
/// cosh(a)/sinh(c) = e^(|a|-c) (1 + e^-2|a|) / -expm1(-2c). The operations and their order are
/// those of detail::sinh_ratio and the per-point formulas this replaced (bit-identical results),
/// but what depends on q alone (e^-q, expm1(-2c), c coth c) is computed once per q instead of
/// once per point, and exp(|a| - c) is shared by S and dS/dq. The fit's cost is these
/// transcendental calls, so none is made twice for the same argument:
///  - points at mirrored heights (zeta_k = -zeta_m, as the sweep's samples on |z| <= H/2 are)
///    have the same |a| bit for bit: one evaluation serves both, the sign is the point's own;
///  - two q's are kept: the last one whose dS/dq was asked for (Levenberg-Marquardt asks for
///    the Jacobian at accepted points only, so this is the current point) and the last other
///    one (a trial step). A rejected trial then does not evict the current point, and one
///    cache shared by the fits of the same heights serves the next fit's start from it.
class ShapeCache {
 public:
  explicit ShapeCache(std::vector<double> zeta) : zeta_(std::move(zeta)) { find_mirrors(); }
  const std::vector<double>& zeta() const { return zeta_; }
  const std::vector<double>& S(double q) { return at(q).S; }
  const std::vector<double>& dS_dq(double q) {
    Slot& s = at(q);
    pinned_ = &s == &slot_[0] ? 0 : 1;
    if (!s.have_dS) {
      const double cc = s.c * (1.0 + std::exp(-2.0 * s.c)) / (-s.D);  // c_coth(c)
      const std::size_t n = zeta_.size();
      s.dS.resize(n), cos_.resize(n);
      for (std::size_t k : own_) {
        const double a = zeta_[k] * s.c;
        cos_[k] = s.E[k] * (1.0 + std::exp(-2.0 * std::abs(a))) / (-s.D);  // cosh_over_sinh(a, c)
      }
      for (auto [k, m] : mirror_) cos_[k] = cos_[m];
      for (std::size_t k = 0; k < n; ++k) {
        const double a = zeta_[k] * s.c;
        s.dS[k] = -a * cos_[k] + cc * s.S[k];
      }
      s.have_dS = true;
    }
    return s.dS;
  }

 private:
  struct Slot {
    bool valid = false, have_dS = false;
    double q = 0, c = 0, D = 0;
    std::vector<double> E, S, dS;
  };

  // own_: the points evaluated; mirror_: (k, m) with zeta_k = -zeta_m, m in own_. Sorted
  // heights (every caller's) are paired by one pass from both ends; unsorted ones are all own.
  void find_mirrors() {
    const std::vector<double>& z = zeta_;
    const std::size_t n = z.size();
    std::vector<char> mirrored(n, 0);
    if (n > 1 && std::is_sorted(z.begin(), z.end())) {
      std::size_t i = 0, j = n - 1;
      while (i < j && z[i] < 0 && z[j] > 0) {
        if (-z[i] == z[j]) {
          mirror_.emplace_back(i, j), mirrored[i] = 1;
          ++i, --j;
        } else if (-z[i] > z[j]) {
          ++i;
        } else {
          --j;
        }
      }
    }
    for (std::size_t k = 0; k < n; ++k)
      if (!mirrored[k]) own_.push_back(k);
  }

  Slot& at(double q) {
    for (Slot& s : slot_)
      if (s.valid && s.q == q) return s;
    Slot& s = slot_[1 - pinned_];
    s.q = q, s.valid = true, s.have_dS = false;
    s.c = std::exp(-q);
    s.D = std::expm1(-2.0 * s.c);
    const std::size_t n = zeta_.size();
    s.E.resize(n), s.S.resize(n), R_.resize(n);
    for (std::size_t k : own_) {
      const double x = std::abs(zeta_[k] * s.c);
      s.E[k] = std::exp(x - s.c);
      R_[k] = s.E[k] * std::expm1(-2.0 * x) / s.D;
    }
    for (auto [k, m] : mirror_) s.E[k] = s.E[m], R_[k] = R_[m];
    for (std::size_t k = 0; k < n; ++k) {
      const double a = zeta_[k] * s.c;
      s.S[k] = a < 0 ? -R_[k] : R_[k];
    }
    return s;
  }

  std::vector<double> zeta_;
  std::vector<std::size_t> own_;
  std::vector<std::pair<std::size_t, std::size_t>> mirror_;
  Slot slot_[2];
  int pinned_ = 0;
  std::vector<double> R_, cos_;  // scratch
};

}  // namespace nlrheo::calibration::internal
