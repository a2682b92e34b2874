// Grid sequencing of the 2D solve (docs/numerics.md#grid-sequencing): the coarse fields are the
// scene read at the coarse grid, the prolongation is exact where it should be, and the solution
// is the one Newton finds from the built-in guess, in fewer fine-grid steps. A warm start (a
// sweep's, docs/sweeps.md#field2d) finds the same solution as the cold solve of its scene.
#include <gtest/gtest.h>

#include <cmath>

#include "nlrheo/solvers/grid_sequence2d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

using test2d::scene_from;

void expect_same_nodes(const std::vector<double>& a, const std::vector<double>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (std::isnan(b[k])) {
      EXPECT_TRUE(std::isnan(a[k])) << what << " at " << k;
      continue;
    }
    EXPECT_NEAR(a[k], b[k], 1e-14 * std::max(1.0, std::fabs(b[k]))) << what << " at " << k;
  }
}

TEST(GridSequence2D, CoarseFieldsAreTheSceneReadOnTheCoarseGrid) {
  // Periodic x (n nodes, halved to n/2) and a dirichlet bottom with an expression (n - 1
  // intervals): the coarsest field must equal the scene evaluated on its own coarse grid.
  const Scene2D fine = scene_from(test2d::step_scene(64, 33));
  const std::vector<StressField2D> levels = coarse_fields(fine.field, 8);
  // 32 x 17, 16 x 9, then x alone (8 intervals in z cannot halve to >= 8): 8 x 9.
  ASSERT_EQ(levels.size(), 3u);
  const StressField2D& c = levels.front();
  EXPECT_EQ(c.n_x, 8);
  EXPECT_EQ(c.n_z, 9);
  const Scene2D direct = scene_from(test2d::step_scene(8, 9));
  EXPECT_DOUBLE_EQ(c.h_x, direct.field.h_x);
  EXPECT_DOUBLE_EQ(c.h_z, direct.field.h_z);
  expect_same_nodes(c.x, direct.field.x, "x");
  expect_same_nodes(c.z, direct.field.z, "z");
  expect_same_nodes(c.P, direct.field.P, "P");
  expect_same_nodes(c.mu_a, direct.field.mu_a, "mu_a");
  expect_same_nodes(c.Y, direct.field.Y, "Y");
  expect_same_nodes(c.s_fixed, direct.field.s_fixed, "s_fixed");
}

TEST(GridSequence2D, ProlongationIsExactForBilinearFieldsAndKeepsFixedValues) {
  const Scene2D fine = scene_from(test2d::step_scene(32, 17));
  const std::vector<StressField2D> levels = coarse_fields(fine.field, 8);
  ASSERT_FALSE(levels.empty());
  const StressField2D& c = levels.back();
  // Bilinear in z; in x periodic, so a field that does not depend on x (a bilinear field
  // across the periodic seam would not be periodic).
  auto s_of = [](double z) { return -3 + 0.25 * z; };
  std::vector<double> s(c.size());
  for (int j = 0; j < c.n_z; ++j)
    for (int i = 0; i < c.n_x; ++i) s[c.index(i, j)] = s_of(c.z[j]);
  const StressField2D& f = fine.field;
  const std::vector<double> p = prolong_log_I(c, s, f);
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const std::size_t k = f.index(i, j);
      const double want = std::isnan(f.s_fixed[k]) ? s_of(f.z[j]) : f.s_fixed[k];
      EXPECT_NEAR(p[k], want, 1e-13) << i << "," << j;
    }
  // And along x between the coarse nodes: the mean of its two neighbours, across the seam too.
  std::vector<double> sx(c.size());
  for (int j = 0; j < c.n_z; ++j)
    for (int i = 0; i < c.n_x; ++i) sx[c.index(i, j)] = static_cast<double>(i);
  const std::vector<double> px = prolong_log_I(c, sx, f);
  const int j = 5;  // interior row (not the fixed bottom)
  EXPECT_DOUBLE_EQ(px[f.index(3, j)], 1.5);
  EXPECT_DOUBLE_EQ(px[f.index(f.n_x - 1, j)], 0.5 * (c.n_x - 1));  // between the last and node 0
}

TEST(GridSequence2D, SameSolutionAsFromTheGuessInFewerFineNewtonSteps) {
  const std::string extra = "[solver]\ngrid_sequence=false\n";
  const Scene2D plain = scene_from(test2d::step_scene(128, 65, extra));
  const Scene2D sequenced = scene_from(test2d::step_scene(128, 65));
  Solution2D a, b;
  ASSERT_NO_FATAL_FAILURE(test2d::solve_flowing(plain, a));
  ASSERT_NO_FATAL_FAILURE(test2d::solve_flowing(sequenced, b));
  EXPECT_EQ(a.method, "newton");
  EXPECT_TRUE(a.levels.empty());
  EXPECT_EQ(b.method, "grid_sequence+newton");
  ASSERT_EQ(b.levels.size(), 4u);  // 8 x 9, 16 x 9, 32 x 17, 64 x 33: coarsest first
  EXPECT_EQ(b.levels.front().n_x, 8);
  EXPECT_EQ(b.levels.back().n_z, 33);
  for (const auto& l : b.levels) EXPECT_TRUE(l.converged);
  EXPECT_LT(b.newton.iterations, a.newton.iterations) << b.newton.iterations << " vs " << a.newton.iterations;
  EXPECT_LE(b.newton.iterations, 4) << "from the guess: " << a.newton.iterations;  // 3 where Y is smooth
  // Both converged to the same tolerance: the same discrete solution.
  EXPECT_LT(test2d::max_relative_difference(b.I, a.I), 1e-9);
}

TEST(WarmStart2D, SecantStartIsExactForLinearDependence) {
  const std::vector<double> s1{1.0, -2.0, 0.5}, s2{1.5, -1.0, 0.5};  // s = a + b v at v = 2 and 3
  const std::vector<double> s = secant_start(s1, 2.0, s2, 3.0, 4.5);
  const std::vector<double> want{2.25, 0.5, 0.5};
  for (std::size_t k = 0; k < s.size(); ++k) EXPECT_NEAR(s[k], want[k], 1e-15);
  EXPECT_EQ(secant_start(s1, 2.0, s2, 2.0, 4.5), s2);  // no secant through one value
}

// The step scene with its bottom side's I scaled by `a` (0.05 in step_scene).
Scene2D scaled_bottom(double a) {
  std::string text = test2d::step_scene(64, 33);
  const std::string from = "I='0.05*";
  text.replace(text.find(from), from.size(), "I='" + std::to_string(a) + "*");
  return scene_from(text);
}

TEST(WarmStart2D, WarmStartsFindTheColdSolutionAndTakeTheNewSideValues) {
  const Scene2D A = scaled_bottom(0.05), B = scaled_bottom(0.055), C = scaled_bottom(0.06);
  Solution2D a, b, c;
  ASSERT_NO_FATAL_FAILURE(test2d::solve_flowing(A, a));
  ASSERT_NO_FATAL_FAILURE(test2d::solve_flowing(B, b));
  ASSERT_NO_FATAL_FAILURE(test2d::solve_flowing(C, c));
  // B from A's solution: its own Dirichlet values replace A's in the start.
  const Solution2D bw = solve_scene2d(B, true, &a.s);
  ASSERT_EQ(bw.status, Status2D::Flowing) << bw.message;
  EXPECT_EQ(bw.method, "warm+newton");
  EXPECT_TRUE(bw.levels.empty());
  EXPECT_LE(bw.newton.iterations, 4);
  EXPECT_LT(test2d::max_relative_difference(bw.I, b.I), 1e-9);
  EXPECT_GT(test2d::max_relative_difference(a.I, b.I), 1e-3);  // the two values' solutions differ
  // C from the secant through A and B (the values of the bottom's scale): the same as C's cold solve.
  const std::vector<double> start = secant_start(a.s, 0.05, bw.s, 0.055, 0.06);
  const Solution2D cw = solve_scene2d(C, true, &start);
  ASSERT_EQ(cw.status, Status2D::Flowing) << cw.message;
  EXPECT_EQ(cw.method, "warm+newton");
  EXPECT_LE(cw.newton.iterations, bw.newton.iterations);
  EXPECT_LT(test2d::max_relative_difference(cw.I, c.I), 1e-9);
  // A start of another grid's size is no start: the cold path.
  const std::vector<double> wrong(a.s.size() + 1, 0.0);
  const Solution2D cold = solve_scene2d(C, true, &wrong);
  EXPECT_EQ(cold.method, "grid_sequence+newton");
}

}  // namespace
}  // namespace nlrheo
