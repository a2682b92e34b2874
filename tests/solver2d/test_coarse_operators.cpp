// Rediscretised multigrid coarse operators (docs/numerics.md#coarse-operators): only the
// preconditioner changes, so the solution is the Galerkin one's to the tolerance, on a grid with
// periodic, dirichlet and neumann sides, cold and warm.
#include <gtest/gtest.h>

#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

using test2d::scene_from;

Solution2D solve_with(const std::string& operators, const std::vector<double>* start = nullptr) {
  const Scene2D scene =
      scene_from(test2d::step_scene(128, 65, "[solver]\ncoarse_operators='" + operators + "'\n"));
  EXPECT_EQ(resolve_preconditioner(scene.field, scene.solver.preconditioner), Preconditioner::MG);
  return solve_scene2d(scene, true, start);
}

TEST(CoarseOperators, RediscretisedGivesTheGalerkinSolution) {
  const Solution2D galerkin = solve_with("galerkin");
  const Solution2D rediscretised = solve_with("rediscretised");
  ASSERT_EQ(galerkin.status, Status2D::Flowing) << galerkin.message;
  ASSERT_EQ(rediscretised.status, Status2D::Flowing) << rediscretised.message;
  EXPECT_EQ(rediscretised.method, "grid_sequence+newton");
  // The preconditioner is as good: Newton takes as many steps, GMRES a few more at most.
  EXPECT_EQ(rediscretised.newton.iterations, galerkin.newton.iterations);
  EXPECT_LE(rediscretised.newton.linear_iterations, galerkin.newton.linear_iterations + 6);
  EXPECT_LT(test2d::max_relative_difference(rediscretised.I, galerkin.I), 1e-10);
  // A warm start 2 % off: the rediscretised levels are made again from the new iterate.
  std::vector<double> start = galerkin.s;
  for (double& s : start) s += 0.02;
  const Solution2D warm = solve_with("rediscretised", &start);
  ASSERT_EQ(warm.status, Status2D::Flowing) << warm.message;
  EXPECT_LT(test2d::max_relative_difference(warm.I, galerkin.I), 1e-10);
}

}  // namespace
}  // namespace nlrheo
