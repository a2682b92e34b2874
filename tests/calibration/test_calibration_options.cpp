// CalibrationOptions::broken_rules and validate: the calibration's option rules, one text per
// rule, the option named the caller's way (a flag of `nlrheo calibrate`, a campaign key).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "nlrheo/core/error.hpp"
#include "nlrheo/estimators/calibration_run.hpp"

namespace nlrheo {
namespace {

using K = CalibrationKey;

std::string flag(K k) {
  switch (k) {
    case K::Alpha: return "--alpha";
    case K::GivenLaw: return "--rheology";
    case K::NonlinearFit: return "--nonlinear-fit";
    default: return member_name(k);
  }
}

TEST(CalibrationOptions, DefaultsBreakNoRule) {
  EXPECT_TRUE(CalibrationOptions{}.broken_rules().empty());
  EXPECT_NO_THROW(CalibrationOptions{}.validate());
}

TEST(CalibrationOptions, ValidateNamesTheKeyTheCallersWay) {
  CalibrationOptions o;
  o.steps.fixed_alpha = -1;
  try {
    o.validate(flag);
    FAIL() << "alpha = -1 accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--alpha = -1: must be > 0");
  }
  o.steps.fixed_alpha = 1;
  o.steps.given_law = PowerLaw{0.3, 1, 1};
  const auto broken = o.broken_rules(flag);
  ASSERT_EQ(broken.size(), 1u);
  EXPECT_EQ(broken[0].key, K::Alpha);
  EXPECT_EQ(broken[0].text, "with --rheology: alpha is the given law's");
}

TEST(CalibrationOptions, EveryBrokenRuleIsListedOnce) {
  CalibrationOptions o;
  o.steps.linear_window_max = 0;
  o.wall_exclusion = -1;
  o.window_scan = {1, -2};
  o.steps.given_law = PowerLaw{0.3, 1, 1};
  o.mu_only = true;
  o.nonlinear_parameters = NonlinearFitParameters::All;
  o.bulk_creep_options.margin = -1;
  o.bulk_creep_options.window = 0;
  o.creep_mu_c_scan = {0.3, 0};
  o.nu_estimator = "bulk_creep";
  std::vector<K> keys;
  for (const auto& b : o.broken_rules()) keys.push_back(b.key);
  EXPECT_EQ(keys,
            (std::vector<K>{K::LinearWindow, K::WallExclusion, K::WindowScan, K::MuOnly, K::NonlinearFit,
                            K::BulkMargin, K::CreepWindow, K::CreepMuCScan, K::NuEstimator}));
  EXPECT_EQ(o.broken_rules(flag)[2].text, "entry -2: must be >= 0 (grain diameters)");
  EXPECT_EQ(
      o.broken_rules(flag).back().text,
      "= bulk_creep with --nonlinear-fit = all: the top level would mix nu of one estimator with mu(I) of "
      "another; use --nonlinear-fit = nu");
}

}  // namespace
}  // namespace nlrheo
