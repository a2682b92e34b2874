// Observed order of accuracy of both schemes on the smooth shear cell (Gaussian buffer
// forcing, I = I_loc(Y) at the walls), from three nested grids h, h/2, h/4:
// p = log2(|q_h - q_{h/2}| / |q_{h/2} - q_{h/4}|) for the nodal I (max over shared nodes) and
// for the wall velocity (whose quadrature is fourth order too; sixth order with compact6).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// The observed order approaches the formal one as h -> 0; on these grids the asymptotic
// regime is reached to within a few tenths (compact4: the wall velocity's error ratio falls from
// 20 at n = 801 to 16.4 at n = 12801, so the coarse grid is 1601).
constexpr double kOrderTolerance = 0.25;

struct Case {
  const char* scheme;
  int n_coarse;
  double order;
  // compact6: the wall velocity's h^6 error term is much smaller than its h^8 term on these grids
  // (U_w error / h^8 is -5e-4 from n = 401 to 801), so its observed order is ~8 there; the test
  // then asks for at least the formal order.
  bool U_at_least = false;
};

class ConvergenceOrder : public ::testing::TestWithParam<Case> {};

TEST_P(ConvergenceOrder, MatchesFormalOrder) {
  const Case c = GetParam();
  std::vector<Solution1D> sols;
  for (int level = 0; level < 3; ++level) {
    const int n = (c.n_coarse - 1) * (1 << level) + 1;
    sols.push_back(solve_scene(test::scene_from(
        fmt::format("{}[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n[grid]\nn={}\n[solver]\nscheme='{}'\n",
                    test::kFrictional, n, c.scheme))));
    ASSERT_EQ(sols.back().status, FlowStatus::Flowing) << sols.back().message;
  }
  auto nodal_difference = [&](int coarse) {
    double e = 0;
    const auto& a = sols[coarse].I;
    const auto& b = sols[coarse + 1].I;
    for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::fabs(a[i] - b[2 * i]) / a[i]);
    return e;
  };
  const double p_I = std::log2(nodal_difference(0) / nodal_difference(1));
  const double p_U = std::log2(std::fabs(sols[0].wall_velocity - sols[1].wall_velocity) /
                               std::fabs(sols[1].wall_velocity - sols[2].wall_velocity));
  EXPECT_NEAR(p_I, c.order, kOrderTolerance)
      << c.scheme << ": differences " << nodal_difference(0) << ", " << nodal_difference(1);
  if (c.U_at_least) EXPECT_GE(p_U, c.order - kOrderTolerance) << c.scheme;
  else EXPECT_NEAR(p_U, c.order, kOrderTolerance) << c.scheme;
}

INSTANTIATE_TEST_SUITE_P(Schemes, ConvergenceOrder,
                         ::testing::Values(Case{"second_order", 401, 2.0}, Case{"compact4", 1601, 4.0},
                                           Case{"compact6", 401, 6.0, true}),
                         [](const auto& info) { return std::string(info.param.scheme); });

}  // namespace
}  // namespace nlrheo
