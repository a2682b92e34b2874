// The solvers' iteration traces ([solver] verbose = true) go to the sink the program installs,
// one line per Newton iteration, and nowhere when verbose is off (include/nlrheo/core/trace.hpp).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "test_helpers.hpp"

namespace nlrheo {
namespace {

// Installs a capturing sink for the test's lifetime and restores the previous one.
class CapturedTrace {
 public:
  CapturedTrace() : previous_(set_trace_sink([this](std::string_view line) { lines.emplace_back(line); })) {}
  ~CapturedTrace() { set_trace_sink(previous_); }
  std::vector<std::string> lines;

 private:
  TraceSink previous_;
};

std::string cell_scene(bool verbose) {
  return std::string(test::kFrictional) +
         "[cell]\nY_b=0.9\nP_w=0.6\n[grid]\nn=401\n[solver]\nverbose=" + (verbose ? "true" : "false") + "\n";
}

TEST(Trace, VerboseSolveTracesEveryNewtonIterationToTheSink) {
  CapturedTrace trace;
  const Solution1D sol = solve_scene(test::scene_from(cell_scene(true)));
  ASSERT_EQ(sol.status, FlowStatus::Flowing);
  int newton_lines = 0;
  for (const std::string& line : trace.lines) {
    EXPECT_EQ(line.find('\n'), std::string::npos) << "one line per call: " << line;
    if (line.find("newton") != std::string::npos) ++newton_lines;
  }
  // One line per residual check: the initial residual and each iterate.
  EXPECT_GE(newton_lines, sol.newton.iterations);
  EXPECT_GT(newton_lines, 0);
}

TEST(Trace, QuietSolveSendsNothing) {
  CapturedTrace trace;
  const Solution1D sol = solve_scene(test::scene_from(cell_scene(false)));
  ASSERT_EQ(sol.status, FlowStatus::Flowing);
  EXPECT_TRUE(trace.lines.empty());
}

TEST(Trace, SetTraceSinkReturnsThePreviousSink) {
  int calls = 0;
  const TraceSink before = set_trace_sink([&](std::string_view) { ++calls; });
  trace("{} {}", "one", 1);
  const TraceSink mine = set_trace_sink(before);
  EXPECT_EQ(calls, 1);
  ASSERT_TRUE(mine);
  mine("direct");
  EXPECT_EQ(calls, 2);
}

}  // namespace
}  // namespace nlrheo
