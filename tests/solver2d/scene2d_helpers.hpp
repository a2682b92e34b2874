#pragma once
// 2D scenes built in code for the solver2d and mpi tests (the same TOML keys users write), the
// 1D solve they are checked against, and the check that a 2D solve flows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/scene/scene2d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "paper_rheology.hpp"

namespace nlrheo::test2d {

using test::kFrictional;
using test::kFrictionless;

inline Scene2D scene_from(const std::string& toml) {
  ParamReader p = ParamReader::from_string(toml, "<test>");
  Scene2D s = read_scene2d(p);
  p.finish();
  return s;
}

/// A 1D scene (the keys of a 1D scene file) and its solution: what a 2D field that does not
/// depend on x must reproduce.
struct Solved1D {
  Scene scene;
  Solution1D sol;
};

inline Solved1D solve1d_from(const std::string& toml) {
  ParamReader p = ParamReader::from_string(toml, "<1d>");
  Solved1D r{read_scene(p), {}};
  p.finish();
  r.sol = solve_scene(r.scene);
  return r;
}

inline bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

/// Solves `scene` into `sol` and asserts that it flows with a finite I everywhere. The status
/// check is fatal: call it as ASSERT_NO_FATAL_FAILURE(solve_flowing(...)) so that the test stops
/// there, as an ASSERT in its own body would.
inline void solve_flowing(const Scene2D& scene, Solution2D& sol) {
  sol = solve_scene2d(scene);
  ASSERT_EQ(sol.status, Status2D::Flowing) << sol.message;
  EXPECT_TRUE(all_finite(sol.I));
}

/// A field with a step in Y across the line x = L_x/2: flowing (Y = 1.3) on the left, creeping
/// (Y = 0.7) on the right; periodic in x, I_loc at the bottom, neumann at the top.
inline std::string step_scene(int n_x, int n_z, const std::string& extra = "") {
  return std::string(kFrictional) +
         "[field2d]\nL_x=40\nL_z=20\nmu_a='mu_c*(abs(x - L_x/2) < L_x/4 ? 1.3 : 0.7)'\n"
         "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
         "[boundary.bottom]\ntype='dirichlet'\nI='0.05*(1 + "
         "0.5*cos(2*pi*x/L_x))'\n[boundary.top]\ntype='neumann'\n" +
         "[grid]\nn_x=" + std::to_string(n_x) + "\nn_z=" + std::to_string(n_z) + "\n" + extra;
}

inline double max_relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double e = 0;
  for (std::size_t k = 0; k < a.size(); ++k) e = std::max(e, std::fabs(a[k] - b[k]) / std::fabs(b[k]));
  return e;
}

}  // namespace nlrheo::test2d
