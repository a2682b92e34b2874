// The relaxation length read from computed profiles against the analytic l_< and l_>
// (Bouzid et al. 2013, eqs. ellbelow / ellabove).
//
// Slab of uniform Y, thickness 12 l, a small perturbation of I at the bottom wall and
// dI/dz = 0 at the top. In linear response delta I = I - I_loc(Y) is A e^{-z/l} + B e^{z/l},
// for which (dI(z+a) + dI(z-a)) / (2 dI(z)) = cosh(a/l) exactly: l is read off the profile
// with a = l, at z = 4 l (far from both walls' corrections, well above round-off).
#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// Issue 2's bar: 1e-4 relative. Contributions: discretisation (h = l/50: 2nd order
// h^2/(24 l^2) = 1.7e-5, compact4 far smaller) and non-linearity (perturbation 1e-6 relative
// above yield; I_wall = 1e-14 below yield, so b I^alpha / (mu_c (1 - Y)) < 1e-6).
constexpr double kLengthTolerance = 1e-4;
constexpr double kPointsPerLength = 50;
constexpr double kPerturbation = 1e-6;
constexpr double kCreepWallI = 1e-14;

struct Case {
  const char* rheology;
  const char* name;
  double Y;
  const char* scheme;
};

class RelaxationLength : public ::testing::TestWithParam<Case> {};

TEST_P(RelaxationLength, MatchesAnalytic) {
  const Case c = GetParam();
  // The analytic length decides the slab and the grid.
  Scene probe = test::scene_from(
      fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nY={}\n[boundary.bottom]\ntype='neumann'\n"
                  "[boundary.top]\ntype='neumann'\n",
                  c.rheology, c.Y));
  const double ell = relaxation_length(probe.rheology, c.Y);
  const double I_b = I_loc_of(probe.rheology.law, c.Y * critical_friction(probe.rheology.law));
  const double I_wall = c.Y > 1 ? I_b * (1 + kPerturbation) : kCreepWallI;
  const int n = static_cast<int>(12 * kPointsPerLength) + 1;

  const Scene scene = test::scene_from(
      fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nL={:.17g}\nY={}\nP=1\n[grid]\nn={}\n"
                  "[solver]\nscheme='{}'\ntolerance=1e-30\n"
                  "[boundary.bottom]\ntype='dirichlet'\nI={:.17g}\n[boundary.top]\ntype='neumann'\n",
                  c.rheology, 12 * ell, c.Y, n, c.scheme, I_wall));
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;

  const auto k = static_cast<std::size_t>(kPointsPerLength);  // a = l
  const std::size_t i = 4 * k;
  auto dI = [&](std::size_t j) { return sol.I[j] - I_b; };
  const double ratio = (dI(i + k) + dI(i - k)) / (2 * dI(i));
  const double ell_read = static_cast<double>(k) * sol.field.h / std::acosh(ratio);
  EXPECT_NEAR(ell_read / ell, 1.0, kLengthTolerance)
      << c.name << " Y = " << c.Y << ": read " << ell_read << ", analytic " << ell;
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (double Y : {0.1, 0.5, 0.9, 0.98, 1.02, 1.1, 1.5, 2.0}) {
    for (const char* scheme : {"compact4", "second_order"}) {
      cases.push_back({test::kFrictional, "frictional", Y, scheme});
      cases.push_back({test::kFrictionless, "frictionless", Y, scheme});
    }
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(PaperParameters, RelaxationLength, ::testing::ValuesIn(all_cases()),
                         [](const auto& info) {
                           return test::param_name(
                               fmt::format("{} Y {} {}", info.param.name, info.param.Y, info.param.scheme));
                         });

}  // namespace
}  // namespace nlrheo
