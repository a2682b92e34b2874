// A Solver2DContext keeps the fine grid's PETSc objects from one solve_scene2d call to the next
// (a field2d sweep's values, docs/sweeps.md#field2d): the answers are those of solves without it,
// bit for bit, and a scene of another grid, other solver options or another communicator gets
// objects of its own instead of the kept ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

// The step scene with its bottom side's I scaled by `a` (0.05 in step_scene): its solution
// changes with `a`, its grid does not.
Scene2D scaled_bottom(double a, int n_x = 64, int n_z = 33, const std::string& extra = "") {
  std::string text = test2d::step_scene(n_x, n_z, extra);
  const std::string from = "I='0.05*";
  text.replace(text.find(from), from.size(), "I='" + std::to_string(a) + "*");
  return test2d::scene_from(text);
}

// Everything a sweep's row and the next value's start are made of, compared exactly.
void expect_identical(const Solution2D& a, const Solution2D& b, const char* what) {
  EXPECT_EQ(a.status, b.status) << what;
  EXPECT_EQ(a.method, b.method) << what;
  EXPECT_EQ(a.newton.iterations, b.newton.iterations) << what;
  EXPECT_EQ(a.newton.linear_iterations, b.newton.linear_iterations) << what;
  EXPECT_EQ(a.newton.residual_evaluations, b.newton.residual_evaluations) << what;
  EXPECT_EQ(a.newton.history, b.newton.history) << what;
  EXPECT_EQ(a.s, b.s) << what;
  EXPECT_EQ(a.I, b.I) << what;
}

// Three values as `nlrheo sweep` solves them: the first cold, the second from the first's
// solution, the third from the secant through both.
std::vector<Solution2D> sweep(const std::vector<Scene2D>& scenes, const std::vector<double>& values,
                              Solver2DContext* context) {
  std::vector<Solution2D> out;
  out.push_back(solve_scene2d(scenes[0], true, nullptr, context));
  out.push_back(solve_scene2d(scenes[1], true, &out[0].s, context));
  const std::vector<double> start = secant_start(out[0].s, values[0], out[1].s, values[1], values[2]);
  out.push_back(solve_scene2d(scenes[2], true, &start, context));
  return out;
}

TEST(Solver2DContext, ASweepWithKeptObjectsIsBitIdenticalToOneWithout) {
  const std::vector<double> values{0.05, 0.055, 0.06};
  const std::vector<Scene2D> scenes{scaled_bottom(values[0]), scaled_bottom(values[1]),
                                    scaled_bottom(values[2])};
  Solver2DContext context;
  const std::vector<Solution2D> kept = sweep(scenes, values, &context);
  const std::vector<Solution2D> fresh = sweep(scenes, values, nullptr);
  EXPECT_EQ(context.built, 1);  // the first value's objects served the other two
  EXPECT_EQ(context.reused, 2);
  for (std::size_t k = 0; k < kept.size(); ++k) {
    ASSERT_EQ(kept[k].status, Status2D::Flowing) << kept[k].message;
    expect_identical(kept[k], fresh[k], ("value " + std::to_string(k)).c_str());
  }
  EXPECT_EQ(kept[2].method, "warm+newton");
  // The values' solutions differ: a solve that kept the last value's stress field would show.
  EXPECT_GT(test2d::max_relative_difference(kept[0].I, kept[2].I), 1e-3);
}

// An anti-plane flow (the velocity's Poisson operator and its CG + GAMG are kept too) whose
// friction rises by `dmu` at every node.
Scene2D antiplane(double dmu) {
  return test2d::scene_from(std::string(test2d::kFrictional) + "[field2d]\nL_x=20\nL_z=30\nmu_a='mu_c*(" +
                            std::to_string(1.2 + dmu) +
                            " - 0.4*z/L_z + 0.1*sin(2*pi*x/L_x))'\n"
                            "velocity='antiplane'\ndirection='pi/2 + 0.2*sin(2*pi*x/L_x)'\n"
                            "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
                            "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='neumann'\n"
                            "[grid]\nn_x=40\nn_z=61\n");
}

TEST(Solver2DContext, TheVelocityOfTheNextValueIsTheOneWithoutKeptObjects) {
  const Scene2D first = antiplane(0), second = antiplane(0.02);
  Solver2DContext context;
  const Solution2D a = solve_scene2d(first, true, nullptr, &context);
  ASSERT_EQ(a.status, Status2D::Flowing) << a.message;
  const Solution2D kept = solve_scene2d(second, true, &a.s, &context);
  const Solution2D fresh = solve_scene2d(second, true, &a.s);
  EXPECT_EQ(context.reused, 1);
  expect_identical(kept, fresh, "anti-plane");
  ASSERT_FALSE(kept.u.empty());
  EXPECT_EQ(kept.u, fresh.u);
  EXPECT_EQ(kept.velocity_mismatch, fresh.velocity_mismatch);
  double du = 0;  // the two values' velocities differ: a kept right-hand side would show
  for (std::size_t k = 0; k < a.u.size(); ++k) du = std::max(du, std::fabs(a.u[k] - kept.u[k]));
  EXPECT_GT(du, 1e-3 * *std::max_element(a.u.begin(), a.u.end()));
}

TEST(Solver2DContext, AnotherGridOptionsOrCommunicatorGetsObjectsOfItsOwn) {
  const Scene2D fine = scaled_bottom(0.05), coarse = scaled_bottom(0.05, 32, 17);
  const Scene2D tight = scaled_bottom(0.05, 64, 33, "[solver]\nksp_rtol=1e-7\n");
  Solver2DContext context;
  const Solution2D a = solve_scene2d(fine, true, nullptr, &context);
  // The coarse grid from a start of the fine grid's size: no start, and no fine-grid objects.
  const Solution2D b = solve_scene2d(coarse, true, &a.s, &context);
  EXPECT_EQ(context.built, 2);
  expect_identical(b, solve_scene2d(coarse), "coarse after fine");
  const Solution2D c = solve_scene2d(fine, true, nullptr, &context);  // back to the fine grid
  EXPECT_EQ(context.built, 3);
  expect_identical(c, a, "fine after coarse");
  const Solution2D d = solve_scene2d(tight, true, nullptr, &context);  // the KSP was set from ksp_rtol
  EXPECT_EQ(context.built, 4);
  expect_identical(d, solve_scene2d(tight), "other ksp_rtol");
  const Solution2D e = solve_scene2d(fine, false, nullptr, &context);  // this rank alone
  EXPECT_EQ(context.built, 5);
  expect_identical(e, solve_scene2d(fine, false), "on this rank alone");
  EXPECT_EQ(context.reused, 0);
  (void)solve_scene2d(fine, false, &e.s, &context);
  EXPECT_EQ(context.reused, 1);
}

}  // namespace
}  // namespace nlrheo
