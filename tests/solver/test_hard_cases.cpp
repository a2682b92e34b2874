// The hard-case matrix, sub-sampled for the default run (the full matrix: tests/slow).
#include "hard_cases.hpp"

namespace nlrheo {
namespace {

class HardCases : public ::testing::TestWithParam<test::HardCase> {};
TEST_P(HardCases, EndFlowingStaticOrClearError) { test::run_hard_case(GetParam()); }
INSTANTIATE_TEST_SUITE_P(Matrix, HardCases, ::testing::ValuesIn(test::hard_matrix(false)),
                         test::HardCaseName{});

class HardCasesCompact6 : public ::testing::TestWithParam<test::HardCase> {};
TEST_P(HardCasesCompact6, EndFlowingStaticOrClearError) { test::run_hard_case(GetParam(), "compact6"); }
INSTANTIATE_TEST_SUITE_P(Matrix, HardCasesCompact6, ::testing::ValuesIn(test::hard_matrix_compact6()),
                         test::HardCaseName{});

// A step in Y (discontinuous stress) and a deep creeping layer where I spans > 100 decades.
TEST(HardCases, StepInStressConverges) {
  const Scene scene =
      test::scene_from(fmt::format("[scene]\ngeometry='slab'\n{}[slab]\nL=60\nY=1.5\n[grid]\nn=1201\n"
                                   "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='neumann'\n",
                                   test::kFrictional));
  StressField1D f = build_stress_field(scene);
  for (std::size_t i = 0; i < f.z.size(); ++i) {
    f.Y[i] = f.z[i] < 30 ? 1.5 : 0.5;  // yield step at z = 30
    f.mu_a[i] = f.Y[i] * 0.267;
  }
  const Solution1D sol = Solver1D(scene, f).solve();
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  test::expect_finite(sol, "step");
  for (double x : sol.I) EXPECT_GT(x, 0);
  // Far above the step I decays with l_< = sqrt(nu/(1 - 0.5)).
  const std::size_t i = 1000;  // z = 50
  const double rate = (std::log(sol.I[i - 20]) - std::log(sol.I[i + 20])) / (40 * sol.field.h);
  EXPECT_NEAR(rate * std::sqrt(8.08 / 0.5), 1.0, 0.05);
}

TEST(HardCases, CreepOverMoreThanHundredDecades) {
  // Y = 0.01, nu = 0.1: l_< = 0.318 d; 100 d of creep is 314 e-folds (136 decades).
  const Scene scene = test::scene_from(
      "[scene]\ngeometry='slab'\n[rheology]\nmu_c=0.094\nb=0.518\nalpha=0.5\nnu=0.1\n"
      "[slab]\nL=100\nY=0.01\n[grid]\nn=20001\n[boundary.bottom]\ntype='dirichlet'\nI=0.1\n"
      "[boundary.top]\ntype='neumann'\n");
  const Solution1D sol = solve_scene(scene);
  ASSERT_EQ(sol.status, FlowStatus::Flowing) << sol.message;
  test::expect_finite(sol, "creep");
  EXPECT_GT(sol.I.back(), 0);
  EXPECT_GT(std::log10(sol.I.front() / sol.I.back()), 100);
  // The log-slope in the middle is 1/l_< to the discretisation's accuracy.
  const std::size_t i = 10000;
  const double rate = (std::log(sol.I[i - 100]) - std::log(sol.I[i + 100])) / (200 * sol.field.h);
  EXPECT_NEAR(rate * std::sqrt(0.1 / 0.99), 1.0, 1e-3);
}

}  // namespace
}  // namespace nlrheo
