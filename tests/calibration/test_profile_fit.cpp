// Tests of the sinh fit of a bulk velocity profile (paper eq. proloc).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "coverage.hpp"
#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/core/error.hpp"

namespace nc = nlrheo::calibration;

namespace {

struct Profile {
  std::vector<double> z, u;
};

/// n points uniformly on [-H/2, H/2] (end points included) from the exact model.
Profile exact_profile(double gd, double ell, double H, double uc, double ue, int n) {
  Profile p;
  for (int k = 0; k < n; ++k) {
    const double z = -0.5 * H + H * k / (n - 1);
    p.z.push_back(z);
    p.u.push_back(nc::sinh_profile(z, gd, ell, uc, ue, H));
  }
  return p;
}

double direct_model(double z, double gd, double ell, double uc, double ue, double H) {
  return uc + gd * z + (ue - gd * H / 2) / std::sinh(H / (2 * ell)) * std::sinh(z / ell);
}

}  // namespace

TEST(SinhProfile, MatchesDirectFormulaAndNeverOverflows) {
  for (double ell : {0.5, 2.0, 7.0, 40.0, 400.0})
    for (double z : {-20.0, -3.3, 0.0, 1.7, 20.0})
      EXPECT_NEAR(nc::sinh_profile(z, 0.01, ell, 0.1, 0.7, 40.0), direct_model(z, 0.01, ell, 0.1, 0.7, 40.0),
                  1e-13);
  // ell = H/2000: sinh(H/(2 ell)) overflows in the direct formula, not here.
  EXPECT_TRUE(std::isinf(std::sinh(1000.0)));
  EXPECT_DOUBLE_EQ(nc::sinh_profile(20.0, 0.01, 0.02, 0.0, 0.7, 40.0), 0.7);
  EXPECT_DOUBLE_EQ(nc::sinh_profile(0.0, 0.01, 0.02, 0.0, 0.7, 40.0), 0.0);
  EXPECT_NEAR(nc::sinh_profile(19.98, 0.01, 0.02, 0.0, 0.7, 40.0), 0.1998 + (0.7 - 0.2) * std::exp(-1.0),
              1e-12);
}

TEST(SinhFit, CertifiedRecoveryNoiseFree) {
  struct Case {
    double gd, ell, H, uc, ue;
  };
  const std::vector<Case> cases = {
      {0.010, 4.5, 45.0, 0.0, 1.0},    // ell = H/10, above yield
      {0.010, 15.0, 45.0, 0.0, 1.0},   // ell = H/3
      {-0.02, 4.0, 40.0, 0.3, -1.2},   // negative shear, offset profile
      {1e-5, 4.5, 45.0, 0.0, 0.05},    // creeping bulk (below yield): gd tiny
      {0.05, 1.2, 45.0, 0.0, 2.0},     // short ell, ~H/40
      {3e-3, 12.0, 45.0, -0.01, 0.2},  // ell ~ H/4
  };
  double worst_gd = 0, worst_ell = 0;
  for (const Case& c : cases)
    for (bool weighted : {false, true}) {
      const Profile p = exact_profile(c.gd, c.ell, c.H, c.uc, c.ue, 91);
      std::vector<double> err;
      if (weighted) err.assign(p.z.size(), 1e-3);
      const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, err, c.H);
      SCOPED_TRACE(f.message);
      EXPECT_TRUE(f.converged);
      EXPECT_EQ(f.points, 91u);
      EXPECT_NEAR(f.u_edge, c.ue, 1e-14);
      EXPECT_NEAR(f.u_center, c.uc, 1e-14);
      const double e_gd = std::abs(f.gamma_dot_inf - c.gd) / std::abs(c.gd);
      const double e_ell = std::abs(f.ell - c.ell) / c.ell;
      EXPECT_LT(e_gd, 1e-8) << "gd " << c.gd << " ell " << c.ell;
      EXPECT_LT(e_ell, 1e-8) << "gd " << c.gd << " ell " << c.ell;
      EXPECT_LT(f.rms_residual, 1e-12);
      worst_gd = std::max(worst_gd, e_gd);
      worst_ell = std::max(worst_ell, e_ell);
      // |correlation(gd, ell)| depends only on ell/H and the point layout (not on the noise):
      // for 91 uniform points it passes 0.99 near ell = H/6, so ell = H/3 is flagged
      // correlated (gd is then poorly determined by the paper's fixed-edge model); degenerate
      // is kept for ell > H/2 and failed fits.
      EXPECT_FALSE(f.degenerate);
      if (c.ell <= c.H / 8) {
        EXPECT_FALSE(f.correlated);
      }
      if (c.ell >= c.H / 4) {
        EXPECT_TRUE(f.correlated);
        EXPECT_GT(std::abs(f.correlation), 0.99);
      }
    }
  std::printf("[ sinh recovery ] worst relative error: gd %.2e, ell %.2e\n", worst_gd, worst_ell);
}

TEST(SinhFit, RecoveryOverAWideRangeOfEllWithoutAGuess) {
  // No caller guess exists: the start comes from the ln(ell) scan. ell from H/200 to H/2.
  const double H = 45;
  for (double f_ell : {1.0 / 200, 1.0 / 50, 1.0 / 20, 1.0 / 7, 1.0 / 4, 1.0 / 2.5})
    for (double gd : {0.03, -0.004}) {
      const double ell = f_ell * H, ue = (gd > 0 ? 1.0 : -0.3);
      const Profile p = exact_profile(gd, ell, H, 0.02, ue, 181);
      const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
      EXPECT_TRUE(f.converged) << f.message;
      EXPECT_NEAR(f.gamma_dot_inf / gd, 1.0, 1e-8) << "ell=" << ell << " " << f.message;
      EXPECT_NEAR(f.ell / ell, 1.0, 1e-8) << "ell=" << ell << " " << f.message;
    }
}

TEST(SinhFit, LargeProfilesAreCheap) {
  // 5001 points (a fine continuum grid): O(N) error propagation, no N x N matrices.
  const double H = 45, gd = 0.02, ell = 4.5;
  const int n = 5001;
  Profile p = exact_profile(gd, ell, H, 0.0, 1.0, n);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (double& u : p.u) u += noise(rng);
  const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
  EXPECT_TRUE(f.converged) << f.message;
  EXPECT_NEAR(f.gamma_dot_inf, gd, 4 * f.gamma_dot_inf_err);
  EXPECT_NEAR(f.ell, ell, 4 * f.ell_err);
  // The noise of the two edge points, through u(+-H/2), moves the model coherently over the
  // ~ell/dz points of each boundary layer: E[chi2] (dof_effective) exceeds N - 2 here, and
  // chi2 / dof_effective would rest on two random numbers; sigma comes from the white
  // residuals of the free-edge fit instead.
  EXPECT_GT(f.dof_effective, n - 4);
  EXPECT_NEAR(f.sigma_estimate, 1e-3, 3e-5);
  EXPECT_NEAR(f.chi2, f.rms_residual * f.rms_residual * static_cast<double>(f.points), 1e-12);
  EXPECT_TRUE(std::isnan(nc::fit_sinh_profile(p.z, p.u, std::vector<double>(n, 1e-3), H).sigma_estimate));
}

TEST(SinhFit, RecoveryIgnoresPointsBeyondHalfHeightAndIsOrderIndependent) {
  const double H = 45, gd = 0.01, ell = 6.0, ue = 1.0;
  Profile p = exact_profile(gd, ell, H, 0.0, ue, 46);
  // Buffer points beyond +-H/2 (any values): not fitted; the +-H/2 points fix u_edge.
  for (double z : {23.5, 24.5, -23.5, -24.5}) {
    p.z.push_back(z);
    p.u.push_back(z > 0 ? 5.0 : -5.0);
  }
  // Reverse the order.
  std::reverse(p.z.begin(), p.z.end());
  std::reverse(p.u.begin(), p.u.end());
  const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
  EXPECT_TRUE(f.converged) << f.message;
  EXPECT_EQ(f.points, 46u);
  EXPECT_NEAR(f.gamma_dot_inf / gd, 1.0, 1e-8);
  EXPECT_NEAR(f.ell / ell, 1.0, 1e-8);
}

TEST(SinhFit, EdgeValueInterpolatedOrExtrapolatedWithinOneSpacing) {
  // Bin centres at -H/2 + (k + 1/2) dz: +-H/2 half a spacing outside the data.
  const double H = 40, gd = 0.01, ell = 5.0, ue = 1.0;
  const int n = 40;
  Profile p;
  for (int k = 0; k < n; ++k) {
    const double z = -H / 2 + (k + 0.5) * H / n;
    p.z.push_back(z);
    p.u.push_back(nc::sinh_profile(z, gd, ell, 0.0, ue, H));
  }
  const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
  EXPECT_TRUE(f.u_edge_extrapolated);
  EXPECT_NE(f.message.find("extrapolated"), std::string::npos);
  // Linear extrapolation of a curved profile: u_edge slightly low, ell within a few per cent.
  EXPECT_NEAR(f.u_edge, ue, 0.02);
  EXPECT_NEAR(f.ell, ell, 0.1 * ell);
  // A point exactly at an inner location interpolates linearly between its neighbours.
  Profile q = exact_profile(gd, ell, H, 0.0, ue, 41);
  q.z.back() = 21.0;  // beyond H/2: u(H/2) interpolated between z = 19 and z = 21
  q.u.back() = 3.0;
  const nc::SinhFit g = nc::fit_sinh_profile(q.z, q.u, {}, H);
  EXPECT_FALSE(g.u_edge_extrapolated);
  const double u19 = nc::sinh_profile(19.0, gd, ell, 0.0, ue, H);
  const double u_plus = 0.5 * (u19 + 3.0), u_minus = -ue;
  EXPECT_NEAR(g.u_edge, 0.5 * (u_plus - u_minus), 1e-14);
  EXPECT_NEAR(g.u_center, 0.5 * (u_plus + u_minus), 1e-14);
}

TEST(SinhFit, SeededNoiseTwoSigmaCoverage) {
  // Unweighted (sigma from scatter) and weighted (sigma given), ell = H/10 and ell ~ H/4.
  using nlrheo_test::kSeeds;
  struct Case {
    double ell;
    bool weighted;
  };
  const double H = 45, gd = 0.02, ue = 1.0, sigma = 0.004;
  for (const Case c : {Case{4.5, false}, Case{4.5, true}, Case{12.0, false}, Case{12.0, true}}) {
    nlrheo_test::Coverage cov_gd, cov_ell;
    int degenerate = 0, correlated = 0, converged = 0;
    double pull2_gd = 0, pull2_ell = 0, chi2_over_dof = 0;
    for (int seed = 0; seed < kSeeds; ++seed) {
      std::mt19937_64 rng(1000 + seed);
      std::normal_distribution<double> noise(0.0, sigma);
      Profile p = exact_profile(gd, c.ell, H, 0.0, ue, 46);
      for (double& u : p.u) u += noise(rng);
      std::vector<double> err;
      if (c.weighted) err.assign(p.u.size(), sigma);
      const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, err, H);
      converged += f.converged;
      degenerate += f.degenerate;
      correlated += f.correlated;
      chi2_over_dof += f.chi2 / f.dof_effective / kSeeds;
      const double pg = (f.gamma_dot_inf - gd) / f.gamma_dot_inf_err;
      const double pl = (f.ell - c.ell) / f.ell_err;
      cov_gd.add(seed, f.converged && std::abs(pg) <= 2);  // a failed fit counts as a miss
      cov_ell.add(seed, f.converged && std::abs(pl) <= 2);
      if (!f.converged) continue;
      pull2_gd += pg * pg;
      pull2_ell += pl * pl;
    }
    pull2_gd /= converged;
    pull2_ell /= converged;
    std::printf(
        "[ sinh coverage ] ell=%g %s: 2-sigma gd %.1f%% (first 100: %d%%), ell %.1f%% (%d%%); "
        "rms pull gd %.2f ell %.2f; converged %d/%d, degenerate %d/%d\n",
        c.ell, c.weighted ? "weighted" : "unweighted", 100 * cov_gd.fraction(), cov_gd.in_first100,
        100 * cov_ell.fraction(), cov_ell.in_first100, std::sqrt(pull2_gd), std::sqrt(pull2_ell), converged,
        kSeeds, degenerate, kSeeds);
    // Weighted: the mean chi2 equals the expected chi2 dof_effective (spread 0.01 here).
    if (c.weighted) {
      std::printf("[ sinh coverage ]   mean chi2 / dof_effective = %.3f\n", chi2_over_dof);
      EXPECT_NEAR(chi2_over_dof, 1.0, 0.05);
    }
    if (c.ell < H / 8) {
      EXPECT_EQ(converged, kSeeds);
      EXPECT_EQ(degenerate, 0);
      // Errors neither grossly over- nor under-estimated.
      EXPECT_GT(std::sqrt(pull2_gd), 0.85);
      EXPECT_LT(std::sqrt(pull2_gd), 1.15);
      EXPECT_GT(std::sqrt(pull2_ell), 0.85);
      EXPECT_LT(std::sqrt(pull2_ell), 1.15);
    } else {
      // ell ~ H/4: |correlation| > 0.99, gd known to ~40 %; a rare noise draw curves the
      // profile the "wrong" way (gd H/2 > u_edge) and ell runs away: reported, not hidden.
      EXPECT_GE(converged, 0.98 * kSeeds);
      EXPECT_EQ(correlated, kSeeds);
    }
    EXPECT_GE(cov_gd.fraction(), 0.90);
    EXPECT_GE(cov_ell.fraction(), 0.90);
  }
}

TEST(SinhFit, EdgeNoiseIsPropagated) {
  // The fitted points are nearly exact (sigma 1e-7) and only the two edge points, which fix
  // u(+-H/2), are noisy (sigma 0.01): (J^T J)^-1 alone would report errors ~1e-5 times too
  // small. The propagated errors must cover the edge-induced scatter.
  using nlrheo_test::kSeeds;
  const double H = 45, gd = 0.02, ell = 4.5, ue = 1.0, s_in = 1e-7, s_edge = 0.01;
  nlrheo_test::Coverage cov_gd, cov_ell;
  for (int seed = 0; seed < kSeeds; ++seed) {
    std::mt19937_64 rng(77 + seed);
    std::normal_distribution<double> noise(0.0, 1.0);
    Profile p = exact_profile(gd, ell, H, 0.0, ue, 46);
    std::vector<double> err(p.u.size(), s_in);
    err.front() = err.back() = s_edge;
    for (std::size_t k = 0; k < p.u.size(); ++k) p.u[k] += err[k] * noise(rng);
    const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, err, H);
    cov_gd.add(seed, f.converged && std::abs(f.gamma_dot_inf - gd) <= 2 * f.gamma_dot_inf_err);
    cov_ell.add(seed, f.converged && std::abs(f.ell - ell) <= 2 * f.ell_err);
  }
  std::printf("[ sinh edge noise ] 2-sigma coverage gd %.1f%% (first 100: %d%%), ell %.1f%% (%d%%)\n",
              100 * cov_gd.fraction(), cov_gd.in_first100, 100 * cov_ell.fraction(), cov_ell.in_first100);
  EXPECT_GE(cov_gd.fraction(), 0.90);
  EXPECT_GE(cov_ell.fraction(), 0.90);
}

TEST(SinhFit, JacobianMatchesCentralDifferences) {
  std::vector<double> zeta, v, sig;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int k = 0; k < 30; ++k) {
    zeta.push_back(-1.0 + 2.0 * k / 29.0);
    v.push_back(U(rng));
    sig.push_back(0.5 + 0.5 * (U(rng) + 1.0));
  }
  const nc::LeastSquaresProblem pr = nc::detail::sinh_problem(zeta, v, sig, 0.8);
  for (double g : {-0.5, 0.3, 1.7})
    for (double q : {std::log(0.05), std::log(0.2), std::log(0.7), std::log(2.0)}) {
      Eigen::VectorXd p(2);
      p << g, q;
      Eigen::MatrixXd J(30, 2);
      pr.jacobian(p, J);
      const Eigen::MatrixXd Jn = nc::numerical_jacobian(pr, p);
      EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + J.cwiseAbs().maxCoeff()))
          << "g=" << g << " q=" << q << "\n"
          << J - Jn;
    }
}

// The fit's model evaluations share work between points at mirrored heights and keep two ln ell
// values: each residual and Jacobian must still be the per-point formula bit for bit, at any
// sequence of ln ell (a stale or mismatched cache entry would show here). With g = 0, v = 0,
// sigma = 1, v_edge = 1 the residual is S_k and the Jacobian's second column dS_k/dq.
TEST(SinhFit, ModelIsThePerPointFormulaBitForBit) {
  std::vector<std::vector<double>> heights;
  std::vector<double> mirrored, lopsided, unsorted;
  for (int k = 0; k <= 180; ++k) mirrored.push_back(std::clamp((-22.5 + 0.25 * k) / 22.5, -1.0, 1.0));
  for (int k = 0; k < 37; ++k) lopsided.push_back(-1.0 + 1.9 * k / 36.0);
  lopsided.push_back(1.0);
  unsorted = {0.3, -0.7, 1.0, -1.0, 0.7, 0.0, -0.3, 0.5};
  for (const auto& zeta : {mirrored, lopsided, unsorted}) {
    const std::size_t n = zeta.size();
    const nc::LeastSquaresProblem pr =
        nc::detail::sinh_problem(zeta, std::vector<double>(n, 0.0), std::vector<double>(n, 1.0), 1.0);
    for (double q :
         {std::log(0.05), std::log(2.0), std::log(0.05), std::log(0.3), std::log(2.0), std::log(0.3)}) {
      Eigen::VectorXd p(2);
      p << 0.0, q;
      Eigen::VectorXd r(static_cast<Eigen::Index>(n));
      Eigen::MatrixXd J(static_cast<Eigen::Index>(n), 2);
      pr.residual(p, r);
      pr.jacobian(p, J);
      const double c = std::exp(-q);
      const double cc = c * (1.0 + std::exp(-2.0 * c)) / (-std::expm1(-2.0 * c));
      for (std::size_t k = 0; k < n; ++k) {
        const auto i = static_cast<Eigen::Index>(k);
        const double a = zeta[k] * c, S = nc::detail::sinh_ratio(a, c);
        const double cos =
            std::exp(std::abs(a) - c) * (1.0 + std::exp(-2.0 * std::abs(a))) / (-std::expm1(-2.0 * c));
        EXPECT_EQ(r[i], S) << "zeta=" << zeta[k] << " q=" << q;
        EXPECT_EQ(J(i, 1), -a * cos + cc * S) << "zeta=" << zeta[k] << " q=" << q;
      }
    }
  }
}

TEST(SinhFit, NearlyLinearProfileIsDegenerate) {
  const double H = 45, gd = 0.02;
  for (double ell : {3.0 * H, 1.0 * H}) {
    Profile p = exact_profile(gd, ell, H, 0.0, 0.7, 46);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0.0, 1e-3);
    for (double& u : p.u) u += noise(rng);
    const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
    std::printf("[ sinh degenerate ] ell=%g: fitted ell=%g, correlation=%.6f, message: %s\n", ell, f.ell,
                f.correlation, f.message.c_str());
    EXPECT_TRUE(f.degenerate);
    EXPECT_NE(f.message.find("DEGENERATE"), std::string::npos);
    EXPECT_GT(std::abs(f.correlation), 0.99);
    EXPECT_LE(std::abs(f.correlation), 1.0);
  }
  // A well-resolved profile is not degenerate, and its correlation is moderate.
  const Profile p = exact_profile(gd, 4.5, H, 0.0, 0.7, 46);
  const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, std::vector<double>(46, 1e-3), H);
  EXPECT_FALSE(f.degenerate) << f.message;
  EXPECT_LT(std::abs(f.correlation), 0.99);
}

TEST(SinhFit, EdgeNonlinearityDiagnostic) {
  const double H = 45, gd = 0.02, ell = 4.5;
  for (double ue : {0.5, 0.7, 2.0}) {
    const Profile p = exact_profile(gd, ell, H, 0.0, ue, 91);
    const nc::SinhFit f = nc::fit_sinh_profile(p.z, p.u, {}, H);
    const double a = (ue - gd * H / 2);
    const double expect_edge = gd + a / (ell * std::tanh(H / (2 * ell)));
    EXPECT_NEAR(f.gamma_dot_edge, expect_edge, 1e-8 * std::abs(expect_edge));
    EXPECT_NEAR(f.edge_nonlinearity, std::abs(expect_edge - gd) / gd, 1e-7);
  }
  // linear_window_measure: frictional law, Y_b = 1.2 above yield -> I_loc = 0.2*0.267/1.148.
  const nlrheo::PowerLaw law{0.267, 1.148, 1.0};
  nc::SinhFit f;
  const double I_loc = 0.2 * 0.267 / 1.148;
  f.gamma_dot_edge = 1.1 * I_loc;  // P_b = 1
  EXPECT_NEAR(nc::linear_window_measure(f, law, 1.2, 1.0), 0.1, 1e-12);
  f.gamma_dot_edge = 2.0 * 1e-3;  // P_b = 4: I = 1e-3, below yield at Y_b = 0.8
  EXPECT_NEAR(nc::linear_window_measure(f, law, 0.8, 4.0), 1.148e-3 / (0.267 * 0.2), 1e-12);
  EXPECT_TRUE(std::isinf(nc::linear_window_measure(f, law, 1.0, 1.0)));
  EXPECT_THROW(nc::linear_window_measure(f, law, 0.8, 0.0), nlrheo::InputError);
}

TEST(SinhFit, BadInputIsInputError) {
  const Profile p = exact_profile(0.01, 4.5, 45, 0, 1, 20);
  const std::vector<double> z = p.z, u = p.u;
  std::vector<double> short_u(u.begin(), u.end() - 1);
  EXPECT_THROW(nc::fit_sinh_profile(z, short_u, {}, 45), nlrheo::InputError);
  EXPECT_THROW(nc::fit_sinh_profile(z, u, std::vector<double>(19, 1e-3), 45), nlrheo::InputError);
  std::vector<double> bad_err(20, 1e-3);
  bad_err[4] = 0;
  EXPECT_THROW(nc::fit_sinh_profile(z, u, bad_err, 45), nlrheo::InputError);
  bad_err[4] = -1e-3;
  EXPECT_THROW(nc::fit_sinh_profile(z, u, bad_err, 45), nlrheo::InputError);
  bad_err[4] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(nc::fit_sinh_profile(z, u, bad_err, 45), nlrheo::InputError);
  std::vector<double> bad_u = u;
  bad_u[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(nc::fit_sinh_profile(z, bad_u, {}, 45), nlrheo::InputError);
  std::vector<double> bad_z = z;
  bad_z[3] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(nc::fit_sinh_profile(bad_z, u, {}, 45), nlrheo::InputError);
  bad_z = z;
  bad_z[3] = bad_z[4];
  EXPECT_THROW(nc::fit_sinh_profile(bad_z, u, {}, 45), nlrheo::InputError);
  EXPECT_THROW(nc::fit_sinh_profile(z, u, {}, 0.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_sinh_profile(z, u, {}, -45.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_sinh_profile(z, u, {}, std::numeric_limits<double>::quiet_NaN()), nlrheo::InputError);
  // Too few points inside |z| < H/2.
  const std::vector<double> z4 = {-22.5, -1.0, 1.0, 22.5}, u4 = {-1, -0.01, 0.01, 1};
  EXPECT_THROW(nc::fit_sinh_profile(z4, u4, {}, 45), nlrheo::InputError);
  // Data far short of +-H/2: u(H/2) cannot be read off.
  EXPECT_THROW(nc::fit_sinh_profile(z, u, {}, 90), nlrheo::InputError);
  // The message names the argument and the rule.
  try {
    nc::fit_sinh_profile(z, short_u, {}, 45);
    ADD_FAILURE() << "no throw";
  } catch (const nlrheo::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lengths must match"), std::string::npos) << e.what();
  }
}
