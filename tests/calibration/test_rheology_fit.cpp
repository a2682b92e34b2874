// Tests of the mu(I) power-law fit and the nu fit from relaxation lengths.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include "coverage.hpp"
#include "nlrheo/calibration/rheology_fit.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nc = nlrheo::calibration;

namespace {

struct Law {
  double mu_c, b, alpha;
};
// Paper calibration: frictional, frictionless (Bouzid et al., PRL 111, 238301, 2013).
const Law kFrictional{0.267, 1.148, 1.0};
const Law kFrictionless{0.094, 0.518, 0.5};

std::vector<double> log_grid(double lo, double hi, int n) {
  std::vector<double> x;
  for (int k = 0; k < n; ++k) x.push_back(std::exp(std::log(lo) + std::log(hi / lo) * k / (n - 1)));
  return x;
}

std::vector<double> mu_of(const Law& l, const std::vector<double>& I) {
  const nlrheo::PowerLaw law{l.mu_c, l.b, l.alpha};
  std::vector<double> mu;
  for (double i : I) mu.push_back(law.mu(i));
  return mu;
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

/// Y below and above 1 and the exact lengths of the full rheology.
struct Lengths {
  std::vector<double> Y, ell;
};
const std::vector<double> kY12 = {0.6, 0.7, 0.8, 0.9, 0.95, 0.98, 1.02, 1.05, 1.1, 1.2, 1.35, 1.6};
Lengths exact_lengths(const Law& l, double nu, const std::vector<double>& Ys = kY12) {
  const nlrheo::Rheology r{nlrheo::PowerLaw{l.mu_c, l.b, l.alpha}, nu};
  Lengths out;
  for (double Y : Ys) {
    out.Y.push_back(Y);
    out.ell.push_back(nlrheo::relaxation_length(r, Y));
  }
  return out;
}

}  // namespace

TEST(MuFit, CertifiedRecoveryNoiseFree) {
  const std::vector<double> I = log_grid(1e-4, 1e-1, 16);
  double worst = 0;
  for (const Law& l : {kFrictional, kFrictionless, Law{0.5, 0.2, 1.7}})
    for (bool weighted : {false, true})
      for (bool fix : {false, true}) {
        const std::vector<double> mu = mu_of(l, I);
        std::vector<double> err;
        if (weighted) err.assign(I.size(), 2e-3);
        const std::optional<double> fa = fix ? std::optional<double>(l.alpha) : std::nullopt;
        const nc::MuFit f = nc::fit_mu_power_law(I, mu, err, fa);
        SCOPED_TRACE(f.message);
        EXPECT_TRUE(f.converged);
        EXPECT_LT(rel(f.mu_c.value, l.mu_c), 1e-8);
        EXPECT_LT(rel(f.b.value, l.b), 1e-8);
        EXPECT_LT(rel(f.alpha.value, l.alpha), 1e-8);
        worst =
            std::max({worst, rel(f.mu_c.value, l.mu_c), rel(f.b.value, l.b), rel(f.alpha.value, l.alpha)});
        EXPECT_EQ(f.dof, static_cast<int>(I.size()) - (fix ? 2 : 3));
        if (fix) {
          EXPECT_EQ(f.alpha.error, 0.0);
          EXPECT_EQ(f.covariance(2, 2), 0.0);
          EXPECT_EQ(f.covariance(0, 2), 0.0);
        }
      }
  std::printf("[ mu recovery ] worst relative error %.2e\n", worst);
}

TEST(MuFit, SeededNoiseTwoSigmaCoverage) {
  // 30 points: with sigma from the scatter (unweighted) the pulls are Student-t with dof
  // degrees of freedom, P(|t| < 2) = 0.945 at dof = 27 (0.93 at dof = 13), Gaussian 0.954.
  const std::vector<double> I = log_grid(1e-4, 1e-1, 30);
  const double sigma = 2e-3;
  for (const Law& l : {kFrictional, kFrictionless})
    for (bool weighted : {false, true})
      for (bool fix : {false, true}) {
        using nlrheo_test::kSeeds;
        nlrheo_test::Coverage c_mc, c_b, c_a;
        int conv = 0;
        for (int seed = 0; seed < kSeeds; ++seed) {
          std::mt19937_64 rng(500 + seed);
          std::normal_distribution<double> noise(0.0, sigma);
          std::vector<double> mu = mu_of(l, I);
          for (double& m : mu) m += noise(rng);
          std::vector<double> err;
          if (weighted) err.assign(I.size(), sigma);
          const std::optional<double> fa = fix ? std::optional<double>(l.alpha) : std::nullopt;
          const nc::MuFit f = nc::fit_mu_power_law(I, mu, err, fa);
          conv += f.converged;
          c_mc.add_pull(seed, f.converged, (f.mu_c.value - l.mu_c) / f.mu_c.error);
          c_b.add_pull(seed, f.converged, (f.b.value - l.b) / f.b.error);
          if (fix) c_a.add(seed, f.converged && f.alpha.value == l.alpha && f.alpha.error == 0);
          else c_a.add_pull(seed, f.converged, (f.alpha.value - l.alpha) / f.alpha.error);
        }
        std::printf(
            "[ mu coverage ] (%.3f, %.3f, %.1f) %s alpha %s: converged %d/%d, 2-sigma mu_c %.1f%% "
            "(first 100: %d%%) b %.1f%% (%d%%) alpha %.1f%% (%d%%); rms pull %.2f %.2f %.2f\n",
            l.mu_c, l.b, l.alpha, weighted ? "weighted  " : "unweighted", fix ? "fixed" : "free ", conv,
            kSeeds, 100 * c_mc.fraction(), c_mc.in_first100, 100 * c_b.fraction(), c_b.in_first100,
            100 * c_a.fraction(), c_a.in_first100, c_mc.rms_pull(), c_b.rms_pull(), c_a.rms_pull());
        EXPECT_EQ(conv, kSeeds);
        EXPECT_GE(c_mc.fraction(), 0.90);
        EXPECT_GE(c_b.fraction(), 0.90);
        EXPECT_GE(c_a.fraction(), 0.90);
        for (const auto* c : {&c_mc, &c_b}) {
          EXPECT_GT(c->rms_pull(), 0.85);
          EXPECT_LT(c->rms_pull(), 1.15);
        }
        if (!fix) {
          EXPECT_GT(c_a.rms_pull(), 0.85);
          EXPECT_LT(c_a.rms_pull(), 1.15);
        }
      }
}

TEST(MuFit, JacobianMatchesCentralDifferences) {
  const std::vector<double> I = log_grid(1e-4, 1e-1, 12);
  std::vector<double> mu = mu_of(kFrictionless, I), sig(I.size());
  for (std::size_t k = 0; k < I.size(); ++k) sig[k] = 1e-3 * (1.0 + static_cast<double>(k % 3));
  for (std::optional<double> fa : {std::optional<double>{}, std::optional<double>{0.7}}) {
    const nc::LeastSquaresProblem pr = nc::detail::mu_problem(I, mu, sig, fa);
    for (const Law& at : {kFrictional, kFrictionless, Law{0.05, 3.0, 0.2}}) {
      Eigen::VectorXd p(static_cast<Eigen::Index>(pr.n_params));
      p[0] = std::log(at.mu_c);
      p[1] = std::log(at.b);
      if (!fa) p[2] = std::log(at.alpha);
      Eigen::MatrixXd J(static_cast<Eigen::Index>(I.size()), p.size());
      pr.jacobian(p, J);
      const Eigen::MatrixXd Jn = nc::numerical_jacobian(pr, p);
      EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + J.cwiseAbs().maxCoeff())) << J - Jn;
    }
  }
}

TEST(MuFit, BadInputIsInputError) {
  const std::vector<double> I = log_grid(1e-4, 1e-1, 6);
  const std::vector<double> mu = mu_of(kFrictional, I);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(nc::fit_mu_power_law(I, std::vector<double>(5, 0.3), {}), nlrheo::InputError);
  EXPECT_THROW(nc::fit_mu_power_law(I, mu, std::vector<double>(5, 1e-3)), nlrheo::InputError);
  std::vector<double> bad = I;
  bad[2] = 0;
  EXPECT_THROW(nc::fit_mu_power_law(bad, mu, {}), nlrheo::InputError);
  bad[2] = -1e-3;
  EXPECT_THROW(nc::fit_mu_power_law(bad, mu, {}), nlrheo::InputError);
  bad = mu;
  bad[1] = nan;
  EXPECT_THROW(nc::fit_mu_power_law(I, bad, {}), nlrheo::InputError);
  std::vector<double> err(6, 1e-3);
  err[0] = 0;
  EXPECT_THROW(nc::fit_mu_power_law(I, mu, err), nlrheo::InputError);
  EXPECT_THROW(nc::fit_mu_power_law(I, mu, {}, -1.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_mu_power_law(I, mu, {}, nan), nlrheo::InputError);
  // 3 points, 3 parameters: no dof. 3 points with alpha fixed: fine.
  const std::vector<double> I3(I.begin(), I.begin() + 3), mu3(mu.begin(), mu.begin() + 3);
  EXPECT_THROW(nc::fit_mu_power_law(I3, mu3, {}), nlrheo::InputError);
  EXPECT_NO_THROW(nc::fit_mu_power_law(I3, mu3, {}, 1.0));
  // Weighted, 3 points for 3 parameters: exactly determined, errors from the sigmas.
  const nc::MuFit w3 = nc::fit_mu_power_law(I3, mu3, std::vector<double>(3, 1e-3));
  EXPECT_EQ(w3.dof, 0);
  EXPECT_TRUE(std::isfinite(w3.mu_c.error) && w3.mu_c.error > 0);
  const std::vector<double> I2(I.begin(), I.begin() + 2), mu2(mu.begin(), mu.begin() + 2);
  EXPECT_THROW(nc::fit_mu_power_law(I2, mu2, std::vector<double>(2, 1e-3)), nlrheo::InputError);
  try {
    nc::fit_mu_power_law(I, mu, err);
    ADD_FAILURE() << "no throw";
  } catch (const nlrheo::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mu_err[0]"), std::string::npos) << e.what();
  }
}

TEST(NuFit, CertifiedRecoveryFromBothSides) {
  double worst = 0;
  for (auto [l, nu] : {std::pair{kFrictionless, 7.83}, std::pair{kFrictional, 8.08}})
    for (bool weighted : {false, true}) {
      const Lengths d = exact_lengths(l, nu);
      std::vector<double> err;
      if (weighted)
        for (double e : d.ell) err.push_back(0.05 * e);
      const nc::NuFit f = nc::fit_nu(d.Y, d.ell, err, l.alpha);
      SCOPED_TRACE(f.message);
      EXPECT_TRUE(f.converged);
      EXPECT_LT(rel(f.nu.value, nu), 1e-8);
      worst = std::max(worst, rel(f.nu.value, nu));
      EXPECT_EQ(f.points_below, 6u);
      EXPECT_EQ(f.points_above, 6u);
      EXPECT_EQ(f.dof, 11);
    }
  std::printf("[ nu recovery ] worst relative error %.2e\n", worst);
  // The alpha that enters l_>: frictionless lengths fitted with alpha = 1 are not consistent.
  const Lengths d = exact_lengths(kFrictionless, 7.83);
  const nc::NuFit wrong = nc::fit_nu(d.Y, d.ell, {}, 1.0);
  EXPECT_GT(rel(wrong.nu.value, 7.83), 0.05);
}

TEST(NuFit, SeededNoiseTwoSigmaCoverage) {
  // 15 points each side of Y = 1; weighted: 5 % errors; unweighted: equal sigma 0.3 d (the
  // unweighted fit assumes equal sigma and estimates it from the scatter).
  std::vector<double> Ys;
  for (int k = 0; k < 15; ++k) {
    Ys.push_back(0.55 + 0.03 * k);  // 0.55 .. 0.97
    Ys.push_back(1.03 + 0.04 * k);  // 1.03 .. 1.59
  }
  for (auto [l, nu] : {std::pair{kFrictionless, 7.83}, std::pair{kFrictional, 8.08}})
    for (bool weighted : {false, true}) {
      using nlrheo_test::kSeeds;
      nlrheo_test::Coverage c;
      int conv = 0;
      for (int seed = 0; seed < kSeeds; ++seed) {
        std::mt19937_64 rng(900 + seed);
        std::normal_distribution<double> noise(0.0, 1.0);
        Lengths d = exact_lengths(l, nu, Ys);
        std::vector<double> err;
        for (double& e : d.ell) {
          const double s = weighted ? 0.05 * e : 0.3;
          if (weighted) err.push_back(s);
          e += s * noise(rng);
        }
        const nc::NuFit f = nc::fit_nu(d.Y, d.ell, err, l.alpha);
        conv += f.converged;
        c.add_pull(seed, f.converged, (f.nu.value - nu) / f.nu.error);
      }
      std::printf(
          "[ nu coverage ] nu=%.2f alpha=%.1f %s: converged %d/%d, 2-sigma %.1f%% (first 100: %d%%); "
          "rms pull %.2f\n",
          nu, l.alpha, weighted ? "weighted  " : "unweighted", conv, kSeeds, 100 * c.fraction(),
          c.in_first100, c.rms_pull());
      EXPECT_EQ(conv, kSeeds);
      EXPECT_GE(c.fraction(), 0.90);
      EXPECT_GT(c.rms_pull(), 0.85);
      EXPECT_LT(c.rms_pull(), 1.15);
    }
}

TEST(NuFit, JacobianMatchesCentralDifferences) {
  const Lengths d = exact_lengths(kFrictionless, 7.83);
  std::vector<double> sig(d.ell.size(), 0.2);
  for (double alpha : {0.5, 1.0}) {
    const nc::LeastSquaresProblem pr = nc::detail::nu_problem(d.Y, d.ell, sig, alpha);
    for (double nu : {1.0, 7.83, 30.0}) {
      Eigen::VectorXd p(1);
      p[0] = std::log(nu);
      Eigen::MatrixXd J(static_cast<Eigen::Index>(d.Y.size()), 1);
      pr.jacobian(p, J);
      const Eigen::MatrixXd Jn = nc::numerical_jacobian(pr, p);
      EXPECT_LT((J - Jn).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + J.cwiseAbs().maxCoeff()));
    }
  }
}

TEST(NuFit, OneSidedDataIsFlaggedInTheMessage) {
  const Lengths d = exact_lengths(kFrictional, 8.08);
  const std::vector<double> Y(d.Y.begin(), d.Y.begin() + 6), ell(d.ell.begin(), d.ell.begin() + 6);
  const nc::NuFit f = nc::fit_nu(Y, ell, {}, 1.0);
  EXPECT_TRUE(f.converged);
  EXPECT_NEAR(f.nu.value, 8.08, 1e-8 * 8.08);
  EXPECT_EQ(f.points_above, 0u);
  EXPECT_NE(f.message.find("one side"), std::string::npos);
}

TEST(NuFit, BadInputIsInputError) {
  const Lengths d = exact_lengths(kFrictional, 8.08);
  std::vector<double> Y = d.Y, ell = d.ell;
  EXPECT_THROW(nc::fit_nu(Y, std::vector<double>(3, 1.0), {}, 1.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_nu(Y, ell, std::vector<double>(3, 1.0), 1.0), nlrheo::InputError);
  Y[3] = 1.0;
  try {
    nc::fit_nu(Y, ell, {}, 1.0);
    ADD_FAILURE() << "no throw";
  } catch (const nlrheo::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Y[3] = 1"), std::string::npos) << e.what();
  }
  Y = d.Y;
  Y[0] = -0.5;
  EXPECT_THROW(nc::fit_nu(Y, ell, {}, 1.0), nlrheo::InputError);
  Y = d.Y;
  ell[2] = 0;
  EXPECT_THROW(nc::fit_nu(Y, ell, {}, 1.0), nlrheo::InputError);
  ell[2] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(nc::fit_nu(Y, ell, {}, 1.0), nlrheo::InputError);
  ell = d.ell;
  std::vector<double> err(ell.size(), 0.1);
  err[5] = -0.1;
  EXPECT_THROW(nc::fit_nu(Y, ell, err, 1.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_nu(Y, ell, {}, 0.0), nlrheo::InputError);
  EXPECT_THROW(nc::fit_nu(std::vector<double>{0.8}, std::vector<double>{6.0}, {}, 1.0), nlrheo::InputError);
  const nc::NuFit one =
      nc::fit_nu(std::vector<double>{0.8}, std::vector<double>{6.0}, std::vector<double>{0.3}, 1.0);
  EXPECT_NEAR(one.nu.value, 36.0 * 0.2, 1e-12);          // l_< = sqrt(nu / 0.2)
  EXPECT_NEAR(one.nu.error, 2 * 0.3 / 6.0 * 7.2, 1e-9);  // d nu / nu = 2 d l / l
  EXPECT_THROW(nc::fit_nu(std::vector<double>{}, std::vector<double>{}, std::vector<double>{}, 1.0),
               nlrheo::InputError);
}
