// What the DEM library reports to its caller instead of printing: bad System input as the
// project's InputError (the CLI's exit 2, not an internal error), and the job's progress through
// its on_status callback.
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "helpers.hpp"
#include "job_helpers.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {
namespace {

using testing::Grain;

TEST(SystemInput, PeriodBelowTheNeighbourListsMinimumIsAnInputError) {
  const State s = testing::make_state({Grain{0.5, 0.5, 0.5}, Grain{1.6, 0.5, 0.5}}, 2.3, 20);
  try {
    System sys(s, ContactParams{}, Drive{});
    ADD_FAILURE() << "a 2.3 d period was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("L_x = 2.3"), std::string::npos) << e.what();
  }
}

TEST(SystemInput, NegativeTangentialDashpotIsAnInputError) {
  const State s = testing::make_state({Grain{0.5, 0.5, 0.5}, Grain{1.6, 0.5, 0.5}}, 5, 5);
  ContactParams c;
  c.damp_t = -0.5;
  EXPECT_THROW(System(s, c, Drive{}), InputError);
  c.damp_t = 0.5;
  EXPECT_NO_THROW(System(s, c, Drive{}));
}

TEST(JobReports, ProgressGoesToOnStatusAndEndsWithOneFinishedReport) {
  const auto dir = testing::fresh_dir("reports");
  DemJobOptions o = testing::tiny(dir, {"run.t_transient=1", "run.t_average=1", "measure.blocks=2"});
  o.progress = true;
  std::vector<DemProgress> seen;
  o.on_status = [&](const DemProgress& p) { seen.push_back(p); };
  const DemJobResult r = run_dem_job(o);
  ASSERT_TRUE(r.completed);
  ASSERT_GE(seen.size(), 2u);
  for (std::size_t k = 0; k + 1 < seen.size(); ++k) {
    EXPECT_FALSE(seen[k].finished);
    EXPECT_LE(seen[k].step, seen[k + 1].step);
  }
  EXPECT_TRUE(seen.back().finished);
  EXPECT_EQ(seen.back().step, r.steps_done);
  EXPECT_EQ(seen.back().total, r.steps_done);
  EXPECT_GT(seen.back().steps_per_second, 0.0);
  EXPECT_DOUBLE_EQ(seen.back().time,
                   static_cast<double>(r.steps_done) * r.summary["time_step"]["dt"].get<double>());

  // progress = false: the callback is never called.
  seen.clear();
  o.progress = false;
  ASSERT_TRUE(run_dem_job(o).completed);
  EXPECT_TRUE(seen.empty());
}

}  // namespace
}  // namespace nlrheo::dem
