#pragma once
// The hard-case matrix of issue 4: every combination must end flowing with an independently
// evaluated residual at truncation level, static where theory says so, or in a clear error —
// never NaN/Inf, never a hang, never a crash. Shared by the default (sub-sampled) and the
// `slow` (full) tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/solvers/report.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/threshold.hpp"
#include "test_helpers.hpp"

namespace nlrheo::test {

struct HardCase {
  double Y_b, nu, alpha, H;
  int n;
  const char* walls;  // "local" (always flows) or "neumann" (threshold)
  bool velocity_control;
};

inline std::string describe(const HardCase& c) {
  return fmt::format("Y_b={} nu={} alpha={} H={} n={} walls={} control={}", c.Y_b, c.nu, c.alpha, c.H, c.n,
                     c.walls, c.velocity_control ? "velocity" : "stress");
}

/// The case as a test name: material (alpha = 1: frictional, 0.5: frictionless), Y_b, nu, H,
/// grid, walls and control, e.g. frictional_Y_b_0p999_nu_8_H_10_n_16_local_walls_stress_control.
struct HardCaseName {
  std::string operator()(const ::testing::TestParamInfo<HardCase>& info) const {
    const HardCase& c = info.param;
    return param_name(fmt::format("{} Y_b {} nu {} H {} n {} {} walls {} control",
                                  c.alpha == 1.0 ? "frictional" : "frictionless", c.Y_b, c.nu, c.H, c.n,
                                  c.walls, c.velocity_control ? "velocity" : "stress"));
  }
};

inline std::string hard_scene(const HardCase& c, const std::string& control_line,
                              const char* scheme = "compact4") {
  // Buffers above yield: P_w = Y_b / 1.5 gives Y = 1.5 at the walls (capped at P_b).
  const double P_w = std::min(1.0, c.Y_b / 1.5);
  const PaperMaterial& m = c.alpha == 1.0 ? kPaperFrictional : kPaperFrictionless;
  return fmt::format(
      "[rheology]\nmu_c={}\nb={}\nalpha={}\nnu={}\n[cell]\nH={}\nDelta=5\nP_w={:.17g}\n{}\n[grid]\nn={}\n"
      "[boundary.bottom]\ntype='{}'\n[boundary.top]\ntype='{}'\n[solver]\nscheme='{}'\n",
      m.mu_c, m.b, c.alpha, c.nu, c.H, P_w, control_line, c.n, c.walls, c.walls, scheme);
}

// Independent check of a flowing output, in the I form nu I'' = F = I (1 - mu_a/mu(I)) (the solver
// works in s = ln I):
// 1. the solver's own scheme written in I (second order, or Numerov's
//    nu (I+ - 2I + I-)/h^2 = (F+ + 10F + F-)/12, or compact6's five-point
//    (-F-- + 24F- + 194F + 24F+ - F++)/240, one-sided next to a local wall and mirrored at a
//    Neumann wall) holds to round-off relative to its terms;
// 2. on resolved grids (h below a quarter of the shortest length sqrt(nu)), the plain second-order
//    residual is at truncation level: within 10x its own estimate nu h^2 |d4 I/dz4|/12 (from the
//    fourth difference of the output) plus round-off.
inline void expect_truncation_level_residual(const Scene& scene, const Solution1D& sol,
                                             const std::string& what) {
  const auto& I = sol.I;
  const double h = sol.field.h, nu = scene.rheology.nu;
  constexpr double kRoundOff = 1e-8;        // relative to the largest term of the row
  constexpr double kTruncationFactor = 10;  // the estimate's constant, with room
  const bool compact = scene.solver.scheme == Scheme::Compact4 || scene.solver.scheme == Scheme::Compact6;
  const bool sixth = scene.solver.scheme == Scheme::Compact6;
  const bool resolved = h < 0.25 * std::sqrt(nu);
  std::vector<double> F(I.size());
  for (std::size_t i = 0; i < I.size(); ++i)
    F[i] = I[i] * (1 - sol.field.mu_a[i] / mu_of(scene.rheology.law, I[i]));
  const long last = static_cast<long>(I.size()) - 1;
  // compact6's fourth difference of F at row i, and the sum of its terms' sizes.
  auto fourth_difference = [&](std::size_t i, double& size) {
    static constexpr double kCentred[5] = {1, -4, 6, -4, 1};
    static constexpr double kOneSided[6] = {2, -9, 16, -14, 6, -1};
    const long li = static_cast<long>(i);
    double d = 0;
    size = 0;
    auto add = [&](double w, long j) {
      d += w * F[static_cast<std::size_t>(j)], size += std::fabs(w * F[static_cast<std::size_t>(j)]);
    };
    if (li >= 2 && li + 2 <= last) {
      for (int k = 0; k < 5; ++k) add(kCentred[k], li + k - 2);
    } else if (li < 2 && scene.bottom.type != BoundaryType::Neumann) {
      for (int k = 0; k < 6; ++k) add(kOneSided[k], k);
    } else if (li + 2 > last && scene.top.type != BoundaryType::Neumann) {
      for (int k = 0; k < 6; ++k) add(kOneSided[k], last - k);
    } else {
      for (int k = 0; k < 5; ++k) {
        long j = li + k - 2;
        j = j < 0 ? -j : (j > last ? 2 * last - j : j);
        add(kCentred[k], j);
      }
    }
    return d;
  };
  for (std::size_t i = 1; i + 1 < I.size(); ++i) {
    // Below ~1e-280 double I loses digits (subnormals near 1e-308): only the solver's s = ln I
    // still carries the creep there, so the I-form check stops.
    if (std::min({I[i - 1], I[i], I[i + 1]}) < 1e-280) continue;
    const double lap = nu * (I[i + 1] - 2 * I[i] + I[i - 1]) / (h * h);
    double scale = nu * (I[i + 1] + 2 * I[i] + I[i - 1]) / (h * h) + std::fabs(F[i - 1]) + std::fabs(F[i]) +
                   std::fabs(F[i + 1]);
    double own = lap - (compact ? (F[i + 1] + 10 * F[i] + F[i - 1]) / 12 : F[i]);
    if (sixth) {
      double size = 0;
      const double d4 = fourth_difference(i, size);
      const long li = static_cast<long>(i);
      bool tiny = false;  // the stencil reaches nodes where I lost its digits
      for (long j = std::max(0L, li - 5); j <= std::min(last, li + 5); ++j)
        tiny = tiny || I[static_cast<std::size_t>(j)] < 1e-280;
      if (tiny) continue;
      own += d4 / 240;
      scale += size / 240;
    }
    ASSERT_LE(std::fabs(own), kRoundOff * scale) << what << ": discrete law not satisfied at i = " << i;
    if (!resolved || i < 2 || i + 2 >= I.size()) continue;
    const double d4 = std::fabs(I[i + 2] - 4 * I[i + 1] + 6 * I[i] - 4 * I[i - 1] + I[i - 2]);
    const double truncation = nu * d4 / (12 * h * h);
    ASSERT_LE(std::fabs(lap - F[i]), kTruncationFactor * truncation + kRoundOff * scale)
        << what << ": above truncation level at i = " << i;
  }
}

inline void expect_finite(const Solution1D& sol, const std::string& what) {
  for (const auto* v : {&sol.I, &sol.u, &sol.gamma_dot})
    for (double x : *v) ASSERT_TRUE(std::isfinite(x)) << what;
  ASSERT_TRUE(std::isfinite(sol.wall_velocity)) << what;
}

inline void run_hard_case(const HardCase& c, const char* first_scheme = "compact4") {
  std::string what = describe(c) + " scheme=" + first_scheme;
  const char* scheme = first_scheme;
  Scene stress;
  try {
    stress = scene_from(hard_scene(c, fmt::format("Y_b={:.17g}", c.Y_b), scheme));
  } catch (const InputError& e) {
    // A clear error is an allowed outcome; it must name a key. The one expected here: a grid too
    // coarse for Numerov's scheme, which then must work with the second-order scheme it names.
    const std::string msg = e.what();
    EXPECT_NE(msg.find(" = "), std::string::npos) << what << ": " << msg;
    ASSERT_NE(msg.find(fmt::format("too coarse for \"{}\"", first_scheme)), std::string::npos)
        << what << ": " << msg;
    scheme = "second_order";
    what += " -> second_order";
    stress = scene_from(hard_scene(c, fmt::format("Y_b={:.17g}", c.Y_b), scheme));
  }
  const Solution1D sol = solve_scene(stress);
  if (sol.status == FlowStatus::Failed) {
    ADD_FAILURE() << what << ": failed: " << sol.message;
    return;
  }
  expect_finite(sol, what);
  if (std::string(c.walls) == "neumann") {
    // Theory: static exactly when the lowest eigenvalue is >= 0.
    ASSERT_TRUE(std::isfinite(sol.lambda_min)) << what;
    EXPECT_EQ(sol.status == FlowStatus::Static, sol.lambda_min >= 0) << what;
  } else {
    EXPECT_EQ(sol.status, FlowStatus::Flowing) << what << ": an I > 0 wall always flows";
  }
  if (sol.status == FlowStatus::Flowing) {
    // I > 0 wherever it is representable: a creep of e^-1200 underflows to 0 in double.
    for (double x : sol.s) ASSERT_TRUE(std::isfinite(x)) << what;
    for (double x : sol.I) ASSERT_GE(x, 0) << what;
    expect_truncation_level_residual(stress, sol, what);
    const BulkAnalysis b = analyse_bulk(stress, sol);
    if (b.has_fit && b.fit.converged) {
      EXPECT_TRUE(std::isfinite(b.fit.ell)) << what;
    }
  }
  if (!c.velocity_control || sol.status != FlowStatus::Flowing) return;
  // Velocity control at the stress-controlled run's wall velocity returns its stress.
  const Scene velocity = scene_from(hard_scene(c, fmt::format("U_w={:.17g}", sol.wall_velocity), scheme));
  const Solution1D v = solve_scene(velocity);
  ASSERT_NE(v.status, FlowStatus::Failed) << what << ": " << v.message;
  expect_finite(v, what);
  EXPECT_NEAR(v.tau / sol.tau, 1.0, 1e-8) << what;
}

inline std::vector<HardCase> hard_matrix(bool full) {
  std::vector<HardCase> cases;
  for (double Y : {0.01, 0.5, 0.9, 0.99, 0.999, 1.001, 1.01, 1.1, 10.0, 100.0})
    for (double nu : {0.1, 8.0, 1000.0})
      for (double alpha : {0.5, 1.0})
        for (double H : {10.0, 1000.0})
          for (int n : {16, 100000})
            for (const char* walls : {"local", "neumann"})
              for (bool vc : {false, true}) {
                // Default run: every case at n = 16; at n = 10^5 the near-critical and extreme
                // stresses with the paper's nu. The full matrix is the `slow` label.
                const bool big = n == 100000;
                if (!full && big &&
                    !(nu == 8.0 && (Y == 0.01 || Y == 0.999 || Y == 1.001 || Y == 100.0) && !vc))
                  continue;
                if (vc && std::string(walls) == "neumann")
                  continue;  // a static cell has no wall velocity to aim at
                cases.push_back({Y, nu, alpha, H, n, walls, vc});
              }
  return cases;
}

/// compact6's share of the default run: the paper's nu at n = 16 and the n = 10^5 cases.
inline std::vector<HardCase> hard_matrix_compact6() {
  std::vector<HardCase> cases;
  for (const HardCase& c : hard_matrix(false))
    if (c.nu == 8.0) cases.push_back(c);
  return cases;
}

}  // namespace nlrheo::test
