// What the DEM library reports to its caller instead of printing: bad System input as the
// project's InputError (the CLI's exit 2, not an internal error).
#include <string>

#include <gtest/gtest.h>

#include "helpers.hpp"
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

}  // namespace
}  // namespace nlrheo::dem
