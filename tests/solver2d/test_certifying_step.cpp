// The certifying step (docs/numerics.md#certifying-step): once max|R| meets the tolerance, the
// step that checks the last step's size is solved on the last Jacobian and preconditioner. It
// must find the solution of full Newton steps, and a certifying step that turns out large must
// be followed by full steps until the rule holds.
#include <gtest/gtest.h>

#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

using test2d::scene_from;

Solution2D solve_with(const std::string& solver_keys, const std::vector<double>* start = nullptr) {
  const Scene2D scene = scene_from(test2d::step_scene(128, 65, "[solver]\n" + solver_keys));
  return solve_scene2d(scene, true, start);
}

TEST(CertifyingStep, WarmStartFindsTheSolutionOfFullNewtonSteps) {
  // A start 2 % off the solution everywhere: the first step is large and meets the tolerance,
  // the second certifies it.
  const Solution2D cold = solve_with("certifying_step=false\n");
  ASSERT_EQ(cold.status, Status2D::Flowing) << cold.message;
  std::vector<double> start = cold.s;
  for (double& s : start) s += 0.02;
  const Solution2D full = solve_with("certifying_step=false\n", &start);
  const Solution2D reused = solve_with("", &start);
  ASSERT_EQ(full.status, Status2D::Flowing) << full.message;
  ASSERT_EQ(reused.status, Status2D::Flowing) << reused.message;
  EXPECT_EQ(reused.method, "warm+newton");
  EXPECT_EQ(full.newton.certifying_steps, 0);
  EXPECT_EQ(reused.newton.certifying_steps, 1);
  EXPECT_EQ(reused.newton.iterations, full.newton.iterations);
  EXPECT_LE(reused.newton.residual_norm, 1e-11);
  EXPECT_LT(test2d::max_relative_difference(reused.I, full.I), 1e-10);
  EXPECT_LT(test2d::max_relative_difference(reused.I, cold.I), 1e-10);
}

TEST(CertifyingStep, ALargeCertifyingStepIsFollowedByFullSteps) {
  // A loose tolerance on max|R| is met while the steps are still large: a certifying step then
  // finds a step above max_final_step, a full Newton step follows, and the solve ends only when
  // a last step is small, at the tight solution's accuracy (error ~ step^2).
  const Solution2D tight = solve_with("certifying_step=false\n");
  const Solution2D loose = solve_with("tolerance=1e-4\ngrid_sequence=false\n");
  ASSERT_EQ(loose.status, Status2D::Flowing) << loose.message;
  // Measured: full steps to max|R| = 9e-6, a certifying step (5e-8, its step 2e-4), a full one
  // (step 1.02e-6, just above 1e-6), a certifying one (1e-10): never two certifying in a row.
  EXPECT_GE(loose.newton.certifying_steps, 2) << loose.newton.iterations << " Newton steps";
  EXPECT_LE(2 * loose.newton.certifying_steps, loose.newton.iterations + 1);
  EXPECT_LT(test2d::max_relative_difference(loose.I, tight.I), 1e-8);
}

}  // namespace
}  // namespace nlrheo
