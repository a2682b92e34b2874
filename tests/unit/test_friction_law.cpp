// Friction laws: local inverse, I dmu/dI in the log variable, analytic relaxation lengths.
#include <gtest/gtest.h>

#include <cmath>

#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo {
namespace {

TEST(PowerLaw, LocalInverseAndLogEvaluation) {
  const PowerLaw law{0.094, 0.518, 0.5};
  for (double I : {1e-8, 1e-4, 0.01, 0.3}) {
    EXPECT_NEAR(law.I_loc(law.mu(I)) / I, 1.0, 1e-12);
    const MuEval e = law.at_log(std::log(I));
    EXPECT_NEAR(e.mu, law.mu(I), 1e-15);
    // I dmu/dI by central differences in ln I.
    const double d = 1e-6;
    const double fd = (law.mu(I * std::exp(d)) - law.mu(I * std::exp(-d))) / (2 * d);
    EXPECT_NEAR(e.I_dmu_dI, fd, 1e-9);
  }
  EXPECT_EQ(law.I_loc(0.05), 0.0);  // below mu_c: no local flow
  // s -> -infinity: mu -> mu_c and I dmu/dI -> 0, no infinity (dmu/dI itself is infinite).
  const MuEval deep = law.at_log(-1000);
  EXPECT_EQ(deep.mu, 0.094);
  EXPECT_LT(deep.I_dmu_dI, 1e-200);
}

TEST(JopLaw, LocalInverseSaturationAndLogEvaluation) {
  const JopLaw law{0.38, 0.64, 0.279};
  for (double I : {1e-6, 0.1, 2.0, 50.0}) {
    EXPECT_NEAR(law.I_loc(law.mu(I)) / I, 1.0, 1e-9);
    const double d = 1e-6;
    const double fd = (law.mu(I * std::exp(d)) - law.mu(I * std::exp(-d))) / (2 * d);
    EXPECT_NEAR(law.at_log(std::log(I)).I_dmu_dI, fd, 1e-9);
  }
  EXPECT_TRUE(std::isinf(law.I_loc(0.7)));
  EXPECT_NEAR(law.at_log(800).mu, 0.64, 1e-15);  // no overflow for huge I
}

TEST(RelaxationLength, PaperFormulas) {
  const Rheology frictionless{PowerLaw{0.094, 0.518, 0.5}, 7.83};
  for (double Y : {0.1, 0.5, 0.99})
    EXPECT_NEAR(relaxation_length(frictionless, Y), std::sqrt(7.83 / (1 - Y)), 1e-12);
  for (double Y : {1.01, 1.5, 2.0})
    EXPECT_NEAR(relaxation_length(frictionless, Y), std::sqrt(Y * 7.83 / (0.5 * (Y - 1))), 1e-9);
  EXPECT_TRUE(std::isinf(relaxation_length(frictionless, 1.0)));
}

}  // namespace
}  // namespace nlrheo
