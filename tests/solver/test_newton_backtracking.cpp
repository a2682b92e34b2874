// The serial Newton path on the cases where PETSc's bt line search backtracks or SNES gives up
// (issue 29): the serial path now does these itself (solvers/newton1d_serial.cpp, no PETSc
// module), and must reach SNES's answer: the same verdict, iterations, residual evaluations,
// history and solution (to the solver's tolerance), from the same guess.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

Scene incline_scene(const std::vector<std::string>& overrides = {}) {
  ParamReader p = ParamReader::from_file(std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/incline.toml");
  for (const std::string& o : overrides) p.apply_override(o);
  Scene s = read_scene(p);
  p.finish();
  return s;
}

Scene cell_scene(int n) {
  return test::scene_from(
      fmt::format("{}[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n[grid]\nn={}\n[solver]\nscheme='compact4'\n",
                  test::kFrictional, n));
}

struct HardGuess {
  const char* name;
  std::function<Scene()> scene;
  std::function<void(std::vector<double>&)> perturb;  // of the built-in guess
  const char* reason;                                 // SNES's verdict on it
  bool backtracks;                                    // some step needs the line search
};

std::vector<HardGuess> hard_guesses() {
  // s shifted off the walls: both Dirichlet in a cell, the base only in an incline (free surface).
  const auto shifted = [](double shift, std::size_t walls) {
    return [shift, walls](std::vector<double>& s) {
      for (std::size_t i = 1; i + walls < s.size() + 1; ++i) s[i] += shift;
    };
  };
  const auto bulk = [shifted](double shift) { return shifted(shift, 2); };
  const auto layer = [shifted](double shift) { return shifted(shift, 1); };
  const auto none = [] { return [](std::vector<double>&) {}; };
  return {
      // The shipped incline scene from its own guess (one backtrack): the case that loaded PETSc
      // in a 1D process before the serial path backtracked itself.
      {"incline_scene", [] { return incline_scene(); }, none(), "CONVERGED_FNORM_ABS", true},
      // I e^8 ~ 3000x too large in the bulk of a shear cell: several backtracks.
      {"cell_bulk_plus_8", [] { return cell_scene(353); }, bulk(8), "CONVERGED_FNORM_ABS", true},
      // e^700: exp() overflows at the full steps, bt halves them until the residual is finite.
      {"cell_bulk_plus_700", [] { return cell_scene(353); }, bulk(700), "CONVERGED_FNORM_ABS", true},
      // No sufficient decrease down to min_lambda: SNES's DIVERGED_LINE_SEARCH after 42 iterations.
      {"incline_plus_20", [] { return incline_scene(); }, layer(20), "DIVERGED_LINE_SEARCH", true},
      // Out of iterations while backtracking: DIVERGED_MAX_IT, the last iterate kept.
      {"incline_max_it_3", [] { return incline_scene({"solver.max_iterations=3"}); }, none(),
       "DIVERGED_MAX_IT", true},
      // A zero pivot in the Thomas solve after a backtrack: DIVERGED_LINEAR_SOLVE (PCSHELL's failure).
      {"incline_thin_zero_pivot", [] { return incline_scene({"incline.h=12"}); }, none(),
       "DIVERGED_LINEAR_SOLVE", true},
      // A non-finite residual at the guess: SNES's domain error, nothing iterated.
      {"cell_nan_guess", [] { return cell_scene(45); },
       [](std::vector<double>& s) { s[s.size() / 2] = std::numeric_limits<double>::quiet_NaN(); },
       "DIVERGED_FUNCTION_DOMAIN", false},
  };
}

NewtonResult run(const Scene& scene, const Discretization1D& disc, NewtonBackend backend,
                 std::vector<double>& s) {
  Newton1D newton(disc, NewtonOptions{scene.solver.tolerance, scene.solver.max_iterations, false, backend});
  return newton.solve(s);
}

class NewtonBacktracking : public ::testing::TestWithParam<HardGuess> {};

TEST_P(NewtonBacktracking, SerialReachesSnesAnswerWithoutPetsc) {
  const HardGuess& c = GetParam();
  const Scene scene = c.scene();
  const Solver1D solver(scene);
  std::vector<double> guess = solver.initial_guess();
  c.perturb(guess);
  std::vector<double> s_serial = guess, s_petsc = guess;
  const NewtonResult serial = run(scene, solver.discretization(), NewtonBackend::Serial, s_serial);
  const NewtonResult petsc = run(scene, solver.discretization(), NewtonBackend::Petsc, s_petsc);
  EXPECT_EQ(serial.backend, "serial");
  EXPECT_EQ(petsc.backend, "petsc");
  EXPECT_EQ(petsc.reason, c.reason) << "the case no longer tests what it says";
  // More residuals than one per iteration (and one at the guess): the line search backtracked.
  EXPECT_EQ(petsc.residual_evaluations > petsc.iterations + 1, c.backtracks) << petsc.residual_evaluations;

  EXPECT_EQ(serial.reason, petsc.reason);
  EXPECT_EQ(serial.converged, petsc.converged);
  EXPECT_EQ(serial.iterations, petsc.iterations);
  EXPECT_EQ(serial.residual_evaluations, petsc.residual_evaluations);
  ASSERT_EQ(serial.history.size(), petsc.history.size());
  for (std::size_t k = 0; k < serial.history.size(); ++k)
    EXPECT_NEAR(serial.history[k], petsc.history[k], 1e-10 * petsc.history[k] + 1e-300) << "history " << k;
  // The same iterates up to the norms' rounding (BLAS's sums in SNES, index order here), which
  // the line search's decisions amplify only near a tie: the solution agrees to the tolerance.
  double worst = 0;
  for (std::size_t i = 0; i < guess.size(); ++i) {
    const double d = std::fabs(s_serial[i] - s_petsc[i]);
    worst = std::isnan(s_petsc[i]) ? (std::isnan(s_serial[i]) ? worst : HUGE_VAL) : std::max(worst, d);
  }
  EXPECT_LE(worst, petsc.converged ? 1e-10 : 1e-8) << "max |s_serial - s_petsc|";
}

INSTANTIATE_TEST_SUITE_P(Guesses, NewtonBacktracking, ::testing::ValuesIn(hard_guesses()),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace nlrheo
