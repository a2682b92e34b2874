// Issue 30 item 4: the joint calibration of one law to uniform shear, bulk creep and incline
// thresholds (estimators/joint_fit.hpp; docs/joint_fit.md), on synthetic data sets made by one
// known law: mu(I) points from the law with Gaussian noise, bulk profiles from our own solver
// under the DEM's conditions with block noise (dem_like_profiles.hpp), and stopping-angle
// brackets at whole degrees from the threshold law.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "dem_like_profiles.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/estimators/joint_fit.hpp"

namespace nlrheo {
namespace {
using calibration::ProfileData;
using calibration::StoppingBracket;

// The generator's law: alpha != 1 so that every parameter is tested.
constexpr double kMuC = 0.26, kB = 0.9, kAlpha = 0.8, kNu = 6.0;
// NGF's: mu_s, b (alpha = 1), A.
constexpr double kMuS = 0.27, kBs = 1.1, kA = 1.3;
constexpr double kMuSigma = 0.002;  // the uniform-shear points' noise (the DEM's: 0.002-0.004)

ProfileData bulk_profile(bool ngf, double Y_b, unsigned seed) {
  const std::string law =
      ngf ? fmt::format("model='ngf'\nA={:.17g}\nmu_s={:.17g}\nb={:.17g}\n", kA, kMuS, kBs)
          : fmt::format("law='power'\nmu_c={:.17g}\nb={:.17g}\nalpha={:.17g}\nnu={:.17g}\n", kMuC, kB, kAlpha,
                        kNu);
  const Solution1D sol = test::solve_text(fmt::format(
      "[rheology]\n{}[cell]\nH=30\nDelta=5\nP_b=1\nP_w=0.5\nY_b={:.17g}\n[grid]\nn=1601\n", law, Y_b));
  return test::noisy(test::binned_profile(sol, fmt::format("Y{:.2f}", Y_b), 30, 5, 0.5), seed);
}

std::vector<JointMuPoint> mu_points(bool ngf, double mu_shift, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::vector<JointMuPoint> out;
  for (double I : {2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2}) {
    const double mu = ngf ? kMuS + kBs * I : kMuC + kB * std::pow(I, kAlpha);
    out.push_back({I, mu + mu_shift + kMuSigma * n01(rng), kMuSigma, fmt::format("I = {}", I)});
  }
  return out;
}

// Brackets at whole degrees around the threshold law (as an incline campaign at 1-degree steps).
std::vector<StoppingBracket> brackets(bool ngf, double mu_shift) {
  std::vector<StoppingBracket> out;
  for (double h : {5.0, 7.0, 10.0, 14.0, 20.0, 30.0}) {
    const double f =
        ngf ? calibration::threshold_theta_stop(calibration::ThresholdModel::Ngf, {kMuS + mu_shift, kA}, h)
            : calibration::threshold_theta_stop(calibration::ThresholdModel::Gradient, {kMuC + mu_shift, kNu},
                                                h);
    StoppingBracket b;
    b.h = h, b.theta_stopped = std::floor(f), b.theta_flowing = std::floor(f) + 1;
    b.label = fmt::format("h = {}", h);
    out.push_back(b);
  }
  return out;
}

JointData data_set(bool ngf, double us_shift = 0, double incline_shift = 0) {
  JointData d;
  d.mu_points = mu_points(ngf, us_shift, 7);
  // Three runs below yield (they pin mu_c through l_<^2 = nu/(1 - Y_b)) and one above (b, alpha).
  d.creep_profiles = {bulk_profile(ngf, 0.7, 1), bulk_profile(ngf, 0.85, 2), bulk_profile(ngf, 0.95, 3),
                      bulk_profile(ngf, 1.3, 4)};
  d.brackets = brackets(ngf, incline_shift);
  return d;
}

JointOptions options(bool ngf) {
  JointOptions o;  // a start away from the truth
  o.start = ngf ? std::vector<double>{kMuS * 1.04, kBs * 0.8, kA * 0.8}
                : std::vector<double>{kMuC * 1.04, kB * 0.8, kAlpha * 1.15, kNu * 0.75};
  return o;
}

void expect_recovered(const JointFit& f, const std::vector<double>& truth) {
  ASSERT_TRUE(f.converged) << f.message;
  for (std::size_t j = 0; j < truth.size(); ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    ASSERT_FALSE(f.held[j]) << f.names[j] << ": " << f.why_held[j];
    EXPECT_LT(std::fabs(f.value[i] - truth[j]), 3 * f.error[i])
        << f.names[j] << " " << f.value[i] << " +- " << f.error[i] << ", truth " << truth[j];
    EXPECT_LT(f.error[i], 0.5 * truth[j]) << f.names[j];  // the error means something
    std::printf("[ joint ] %-5s %.5g +- %.2g (truth %.5g)\n", f.names[j].c_str(), f.value[i], f.error[i],
                truth[j]);
  }
  // chi2 per set about its number of points (each set's share of the dof is close to it).
  for (const auto& s : f.sets) {
    ASSERT_TRUE(s.fitted);
    std::printf("[ joint ] %-13s chi2 %.3g on %d points\n", joint_set_name(s.set), s.chi2, s.points);
    if (s.set == JointSet::Incline) {
      EXPECT_EQ(s.inside, s.points);  // the law passes through every bracket it made
      EXPECT_LT(s.chi2, s.points);    // and the deviance is below a chi2's mean
    } else {
      EXPECT_LT(s.chi2, s.points + 4 * std::sqrt(2.0 * s.points)) << joint_set_name(s.set);
    }
  }
}

TEST(JointFit, BlockJacobianMatchesCentralDifferences) {
  for (bool ngf : {false, true}) {
    JointData d = data_set(ngf);
    d.creep_profiles.resize(1);  // one run below yield (depends on every parameter)
    const auto c =
        detail::joint_jacobian_check(d, ngf ? JointModel::Ngf : JointModel::Gradient, options(ngf));
    ASSERT_EQ(c.block.rows(), c.numerical.rows());
    ASSERT_EQ(c.block.cols(), c.numerical.cols());
    for (Eigen::Index j = 0; j < c.block.cols(); ++j) {
      const double scale = c.numerical.col(j).norm();
      ASSERT_GT(scale, 0) << "column " << j;
      EXPECT_LT((c.block.col(j) - c.numerical.col(j)).norm(), 1e-4 * scale)
          << (ngf ? "ngf" : "gradient") << " column " << j;
    }
  }
}

TEST(JointFit, OneGradientLawRecoversItsParametersAndFitsEverySet) {
  const JointCalibration c = calibrate_joint(data_set(false), JointModel::Gradient, options(false));
  expect_recovered(c.joint, {kMuC, kB, kAlpha, kNu});
  ASSERT_EQ(c.leave_one_out.size(), 3u);
  for (const auto& r : c.leave_one_out) {
    std::printf(
        "[ joint ] without %-13s: held-out chi2 %.4g, alone %.4g, consistency %.3g on %d, others %.3g on %d; "
        "law",
        joint_set_name(r.held_out), r.misfit.chi2, r.alone.chi2, r.consistency, r.consistency_dof,
        r.others_consistency, r.others_consistency_dof);
    for (std::size_t j = 0; j < r.without.names.size(); ++j)
      std::printf(" %s %.4g%s", r.without.names[j].c_str(), r.without.value[static_cast<Eigen::Index>(j)],
                  r.without.held[j] ? " (held)" : "");
    std::printf("\n");
    EXPECT_FALSE(r.misfit.fitted);
    // Consistent sets: sharing one law costs a chi2 on consistency_dof (below its 99.9 % point,
    // 18.5 for 4 dof), and a set's own fit is its best.
    EXPECT_GE(r.consistency_dof, 1);
    EXPECT_LT(r.consistency, 18.5) << joint_set_name(r.held_out);
    EXPECT_GE(r.consistency, -1e-6 * (1 + c.joint.chi2));
    EXPECT_LT(r.others_consistency, 18.5) << joint_set_name(r.held_out);
    EXPECT_GE(r.misfit.chi2, r.alone.chi2 * (1 - 1e-6)) << joint_set_name(r.held_out);
  }
  // Without uniform shear the law's b and alpha rest on two bulk runs only; with the incline
  // alone b and alpha are not involved at all and are held, not returned as garbage.
  const auto& incline_alone = c.leave_one_out[2].alone_fit;
  EXPECT_TRUE(incline_alone.held[1] && incline_alone.held[2]);
  EXPECT_FALSE(incline_alone.held[0] || incline_alone.held[3]);
  EXPECT_EQ(incline_alone.value[1], options(false).start[1]);
}

TEST(JointFit, ErrorsAreWhereTheProfileLikelihoodRisesByOne) {
  // Each law parameter held at value + error, the rest (law and nuisances) refitted: chi2 rises
  // by about 1 when the errors carry the nuisances' correlations (the Schur complement of the
  // information) and the brackets' exact curvature.
  const JointData d = data_set(false);
  const JointFit best = fit_joint(d, JointModel::Gradient, options(false));
  ASSERT_TRUE(best.converged) << best.message;
  for (std::size_t j = 0; j < best.names.size(); ++j) {
    JointOptions o = options(false);
    o.start.assign(best.value.data(), best.value.data() + best.value.size());
    o.start[j] += best.error[static_cast<Eigen::Index>(j)];
    o.fixed.assign(best.names.size(), false);
    o.fixed[j] = true;
    const JointFit shifted = fit_joint(d, JointModel::Gradient, o);
    ASSERT_TRUE(shifted.converged) << shifted.message;
    EXPECT_TRUE(shifted.held[j]);
    const double rise = shifted.chi2 - best.chi2;
    std::printf("[ joint ] %-5s held at value + error: chi2 rises by %.3f\n", best.names[j].c_str(), rise);
    EXPECT_GT(rise, 0.7) << best.names[j];
    EXPECT_LT(rise, 1.4) << best.names[j];
  }
}

TEST(JointFit, OneNgfLawRecoversItsParameters) {
  const JointFit f = fit_joint(data_set(true), JointModel::Ngf, options(true));
  expect_recovered(f, {kMuS, kBs, kA});
}

TEST(JointFit, LeaveOneOutFlagsTheSetMadeWithAnotherMuC) {
  // The incline's brackets made with mu_c + 0.03 (the DEM's incline sits ~0.03 above its shear
  // cells): the law of the other two misses them, and only that row has others that agree.
  const JointCalibration c = calibrate_joint(data_set(false, 0, 0.03), JointModel::Gradient, options(false));
  ASSERT_EQ(c.leave_one_out.size(), 3u);
  for (const auto& r : c.leave_one_out)
    std::printf(
        "[ joint ] shifted incline, without %-13s: held-out chi2 %.4g (%d wrong), alone %.4g; against the "
        "others "
        "%.4g on %d, the others among themselves %.4g on %d\n",
        joint_set_name(r.held_out), r.misfit.chi2,
        r.misfit.inside < 0 ? 0 : r.misfit.points - r.misfit.inside, r.alone.chi2, r.consistency,
        r.consistency_dof, r.others_consistency, r.others_consistency_dof);
  const auto& incline = c.leave_one_out[2];
  ASSERT_EQ(incline.held_out, JointSet::Incline);
  EXPECT_GT(incline.consistency, 30.0);         // the incline against the others: far off
  EXPECT_LT(incline.others_consistency, 13.8);  // uniform shear and bulk creep agree (99.9 %, 2-3 dof)
  EXPECT_GT(incline.misfit.points - incline.misfit.inside, 3);  // the law of the others misses the brackets
  // With the incline among the others, they disagree: per dof at least twice as much as uniform
  // shear and bulk creep between themselves (measured 3.1 and 23 against 0.65 per dof; the bulk
  // runs pin mu_c less tightly than uniform shear, so bulk + incline disagree least).
  const double clean = incline.others_consistency / incline.others_consistency_dof;
  for (int k = 0; k < 2; ++k) {
    const auto& r = c.leave_one_out[k];
    ASSERT_GT(r.others_consistency_dof, 0);
    EXPECT_GT(r.others_consistency / r.others_consistency_dof, 2 * clean) << joint_set_name(r.held_out);
  }
  // The joint fit cannot hide it: the incline's deviance under one law is far above its points.
  EXPECT_GT(c.joint.sets[2].chi2, 3.0 * c.joint.sets[2].points);
}

TEST(JointFit, BadInputNamesTheItem) {
  JointData d = data_set(false);
  JointOptions o = options(false);
  o.start.pop_back();
  EXPECT_THROW(fit_joint(d, JointModel::Gradient, o), InputError);
  d.mu_points[0].sigma = 0;
  try {
    fit_joint(d, JointModel::Gradient, options(false));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("I = 0.002"), std::string::npos) << e.what();
  }
  JointData one;
  one.brackets = brackets(false, 0);
  EXPECT_THROW(calibrate_joint(one, JointModel::Gradient, options(false)),
               InputError);  // leave-one-out needs 2
}

}  // namespace
}  // namespace nlrheo
