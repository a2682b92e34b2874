// The serial path's bt line search (solvers/line_search_bt.hpp) on merit functions of lambda
// whose fits are known in closed form, and on the branches a discretisation rarely reaches (a
// residual that stays non-finite, no decrease at all, the evaluation budget). The agreement with
// PETSc's own bt on real solves is test_newton_backtracking.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "../../solvers/line_search_bt.hpp"

namespace nlrheo {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs the search with f = |R(x)|^2 = 1 and slope -1 on g(lambda), recording the trial lambdas.
struct Search {
  std::vector<double> tried;
  template <class G>
  BacktrackResult run(G g, int budget = 1000) {
    return backtrack(1.0, -1.0, BacktrackSettings{}, [&](double lambda) -> std::optional<double> {
      if (static_cast<int>(tried.size()) >= budget) return std::nullopt;
      tried.push_back(lambda);
      return g(lambda);
    });
  }
};

TEST(LineSearchBt, TakesTheFullStepOnSufficientDecrease) {
  Search s;
  const BacktrackResult r = s.run([](double l) { return (1 - l) * (1 - l); });
  EXPECT_EQ(r.outcome, BacktrackOutcome::Accepted);
  EXPECT_EQ(r.lambda, 1.0);
  EXPECT_EQ(s.tried, std::vector<double>{1.0});
}

TEST(LineSearchBt, QuadraticFitFindsTheMinimumOfAQuadraticMerit) {
  // g = f + 2 slope l + c l^2: the fit is exact, its minimum at l = 1/c = 0.25 (within [0.1, 0.5]).
  Search s;
  const BacktrackResult r = s.run([](double l) { return 1 - 2 * l + 4 * l * l; });
  EXPECT_EQ(r.outcome, BacktrackOutcome::Accepted);
  EXPECT_DOUBLE_EQ(r.lambda, 0.25);
  EXPECT_EQ(s.tried.size(), 2u);
}

TEST(LineSearchBt, QuadraticStepIsKeptAboveATenthOfTheLast) {
  // Minimum at l = 1/15: bt takes 0.1 (the safeguard), and that decreases enough.
  Search s;
  const BacktrackResult r = s.run([](double l) { return 1 - 2 * l + 15 * l * l; });
  EXPECT_EQ(r.outcome, BacktrackOutcome::Accepted);
  EXPECT_DOUBLE_EQ(r.lambda, 0.1);
}

TEST(LineSearchBt, CubicFitFindsTheMinimumOfACubicMerit) {
  // g/2 = 1/2 - l + 1000 l^3: the quadratic step (safeguarded to 0.1) fails, the cubic fit through
  // l = 1 and 0.1 is exact: its minimum is at l = sqrt(1/3000).
  Search s;
  const BacktrackResult r = s.run([](double l) { return 2 * (0.5 - l + 1000 * l * l * l); });
  EXPECT_EQ(r.outcome, BacktrackOutcome::Accepted);
  ASSERT_EQ(s.tried.size(), 3u);
  EXPECT_DOUBLE_EQ(s.tried[1], 0.1);
  EXPECT_NEAR(r.lambda, std::sqrt(1.0 / 3000), 1e-12);
}

TEST(LineSearchBt, HalvesTheFullStepWhileTheResidualIsNotFinite) {
  Search s;
  const BacktrackResult r = s.run([](double l) { return l > 0.3 ? kInf : (1 - l) * (1 - l); });
  EXPECT_EQ(r.outcome, BacktrackOutcome::Accepted);
  EXPECT_EQ(s.tried, (std::vector<double>{1.0, 0.5, 0.25}));
  EXPECT_EQ(r.lambda, 0.25);
}

TEST(LineSearchBt, NonFiniteDownToMinLambdaIsSnesDivergence) {
  Search s;
  const BacktrackResult r = s.run([](double) { return std::numeric_limits<double>::quiet_NaN(); });
  EXPECT_EQ(r.outcome, BacktrackOutcome::NonFiniteFull);
  // 1, 1/2, ..., 2^-40 <= 1e-12 < 2^-39
  EXPECT_EQ(s.tried.size(), 41u);
  EXPECT_LE(r.lambda, 1e-12);
}

TEST(LineSearchBt, NoDecreaseAtAllFailsBelowMinLambda) {
  Search s;
  const BacktrackResult r = s.run([](double) { return 1.0; });
  EXPECT_EQ(r.outcome, BacktrackOutcome::NoReduction);
  EXPECT_LE(r.lambda, 1e-12);
  for (std::size_t k = 1; k < s.tried.size(); ++k) {
    EXPECT_GE(s.tried[k], 0.1 * s.tried[k - 1] * (1 - 1e-15));
    EXPECT_LE(s.tried[k], 0.5 * s.tried[k - 1] * (1 + 1e-15));
  }
}

TEST(LineSearchBt, NonFiniteBacktrackFails) {
  Search s;
  const BacktrackResult r = s.run([](double l) { return l == 1.0 ? 4.0 : kInf; });
  EXPECT_EQ(r.outcome, BacktrackOutcome::NonFiniteTrial);
  EXPECT_EQ(s.tried.size(), 2u);
}

TEST(LineSearchBt, StopsWhenTheResidualBudgetIsSpent) {
  Search s;
  const BacktrackResult r = s.run([](double) { return 1.0; }, 2);
  EXPECT_EQ(r.outcome, BacktrackOutcome::OutOfResiduals);
  EXPECT_EQ(s.tried.size(), 2u);
}

}  // namespace
}  // namespace nlrheo
