// Every term's analytic Jacobian against central differences of the residual.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "nlrheo/solvers/discretization1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// Central differences have error ~ eps^(2/3) relative with the step below; entries are O(1).
constexpr double kFdStep = 1e-6;
constexpr double kFdTolerance = 1e-7;

struct Case {
  const char* rheology;
  const char* scheme;
  const char* bottom;
  const char* top;
};

class JacobianTest : public ::testing::TestWithParam<Case> {};

TEST_P(JacobianTest, MatchesCentralDifferences) {
  const Case c = GetParam();
  auto side = [](const char* type, double I) {
    return std::string(type) == "dirichlet" ? fmt::format("type='dirichlet'\nI={}\n", I)
                                            : fmt::format("type='{}'\n", type);
  };
  const Scene scene = test::scene_from(
      fmt::format("{}[cell]\nH=10\nDelta=3\nY_b=0.8\nP_w=0.5\n[grid]\nn=41\n[solver]\nscheme='{}'\n"
                  "[boundary.bottom]\n{}[boundary.top]\n{}",
                  c.rheology, c.scheme, side(c.bottom, 0.05), side(c.top, 0.01)));
  const StressField1D f = build_stress_field(scene);
  auto disc = make_discretization(scene.rheology, f, scene.solver.scheme,
                                  discrete_boundary(scene.rheology, scene.bottom, f.Y.front()),
                                  discrete_boundary(scene.rheology, scene.top, f.Y.back()));
  const std::size_t n = disc->size();
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> U(-12.0, -1.0);  // I from 6e-6 to 0.4: creep to flow
  std::vector<double> s(n);
  for (auto& v : s) v = U(rng);

  if (disc->sixth_order()) {
    // compact6: the residual carries the frozen correction tau (here at s); J stays exact for it.
    std::vector<double> tau(n);
    disc->defect_correction(s.data(), tau.data());
    disc->set_correction(tau);
  }
  Tridiagonal J(n);
  disc->jacobian(s, J);
  std::vector<double> Rp(n), Rm(n);
  for (std::size_t j = 0; j < n; ++j) {
    auto sp = s, sm = s;
    sp[j] += kFdStep;
    sm[j] -= kFdStep;
    disc->residual(sp, Rp);
    disc->residual(sm, Rm);
    for (std::size_t i = 0; i < n; ++i) {
      const double fd = (Rp[i] - Rm[i]) / (2 * kFdStep);
      double analytic = 0;
      if (i == j) analytic = J.diag[i];
      else if (j + 1 == i) analytic = J.lower[i];
      else if (i + 1 == j) analytic = J.upper[i];
      EXPECT_NEAR(analytic, fd, kFdTolerance * (1 + std::fabs(fd))) << "row " << i << " column " << j;
    }
  }
}

const char* kJop = "[rheology]\nlaw='jop'\nmu_s=0.38\nmu_2=0.64\nI_0=0.279\nnu=5.0\n";

INSTANTIATE_TEST_SUITE_P(AllTerms, JacobianTest,
                         ::testing::Values(Case{test::kFrictional, "second_order", "local", "local"},
                                           Case{test::kFrictional, "compact4", "local", "local"},
                                           Case{test::kFrictionless, "second_order", "neumann", "dirichlet"},
                                           Case{test::kFrictionless, "compact4", "dirichlet", "neumann"},
                                           Case{test::kFrictionless, "compact4", "neumann", "neumann"},
                                           Case{kJop, "second_order", "neumann", "neumann"},
                                           Case{kJop, "compact4", "local", "neumann"},
                                           Case{test::kFrictional, "compact6", "local", "local"},
                                           Case{test::kFrictionless, "compact6", "dirichlet", "neumann"},
                                           Case{kJop, "compact6", "neumann", "dirichlet"}),
                         [](const auto& info) {
                           const Case& c = info.param;
                           const char* law = c.rheology == kJop                ? "jop"
                                             : c.rheology == test::kFrictional ? "frictional"
                                                                               : "frictionless";
                           return test::param_name(
                               fmt::format("{} {} bottom {} top {}", law, c.scheme, c.bottom, c.top));
                         });

}  // namespace
}  // namespace nlrheo
