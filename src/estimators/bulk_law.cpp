// The bulk fit's two forward models; see include/nlrheo/estimators/bulk_law.hpp.
#include "nlrheo/estimators/bulk_law.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/estimators/profile_model.hpp"

namespace nlrheo {
namespace {

class GradientBulkLaw final : public BulkLaw {
 public:
  const char* parameter() const override { return "nu"; }
  const char* description() const override { return "the non-local law"; }
  const char* edge_variable() const override { return "I"; }
  std::string set_up(Scene& s, const PowerLaw& law, double nu, double I_lo, double I_hi) const override {
    if (!(nu > 0) || !std::isfinite(nu) || !(law.mu_c > 0))
      return fmt::format("nu = {:.6g}, mu_c = {:.6g}: need both > 0", nu, law.mu_c);
    const double h = s.as<ShearCellParams>().H / (s.n - 1);
    if (h * h / (12 * nu) > kCompact4Limit)
      return fmt::format("nu = {:.6g} too small for the grid (h = {:.4g} d)", nu, h);
    s.rheology = {law, nu};
    s.bottom = {BoundaryType::Dirichlet, I_lo, 1};
    s.top = {BoundaryType::Dirichlet, I_hi, 1};
    return {};
  }
};

class NgfBulkLaw final : public BulkLaw {
 public:
  const char* parameter() const override { return "A"; }
  const char* description() const override {
    return "NGF (A^2 g'' = |mu - mu_s| (g - g_loc), gamma_dot = g mu)";
  }
  const char* edge_variable() const override { return "g"; }
  std::string set_up(Scene& s, const PowerLaw& law, double A, double I_lo, double I_hi) const override {
    if (!(A > 0) || !std::isfinite(A) || !(law.mu_c > 0) || !(law.b > 0))
      return fmt::format("A = {:.6g}, mu_s = {:.6g}, b = {:.6g}: need all > 0", A, law.mu_c, law.b);
    if (law.alpha != 1)
      return fmt::format("alpha = {:.6g}: NGF's local law is mu_s + b I (alpha = 1)", law.alpha);
    const auto& cell = s.as<ShearCellParams>();
    const double tau = cell.Y_b * law.mu_c * cell.P_b, h = cell.H / (s.n - 1);
    // Numerov's rows keep their sign while h^2 |mu - mu_s| / (12 A^2) <= kCompact4Limit, the
    // gradient model's rule with nu = A^2 / |mu - mu_s| (P is linear between table nodes, so
    // |mu - mu_s| is largest at one of them).
    double k = 0;
    for (double P : cell.pressure_P) k = std::max(k, std::fabs(tau / P - law.mu_c));
    if (h * h * k / (12 * A * A) > kCompact4Limit)
      return fmt::format("A = {:.6g} too small for the grid (h = {:.4g} d)", A, h);
    s.rheology = ngf_rheology({A, law.mu_c, law.b});
    const double L = 0.5 * cell.H;
    auto g_at = [&](double z, double I) {
      const double P = shear_cell_pressure(cell, z);
      return I * std::sqrt(P) / (tau / P);  // gamma_dot = I sqrt(P) = g mu
    };
    s.bottom = {BoundaryType::Dirichlet, 0, 1, g_at(-L, I_lo)};
    s.top = {BoundaryType::Dirichlet, 0, 1, g_at(L, I_hi)};
    return {};
  }
};

}  // namespace

const BulkLaw& gradient_bulk_law() {
  static const GradientBulkLaw law;
  return law;
}

const BulkLaw& ngf_bulk_law() {
  static const NgfBulkLaw law;
  return law;
}

}  // namespace nlrheo
