// `nlrheo solve` on the coupled anti-plane scenes (split_bottom, channel): the files it writes and
// what they hold, and bad keys refused before anything is written (exit 2, the key named).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace {

using nlrheo::test_cli::BadInput;
using nlrheo::test_cli::expect_refused;
using nlrheo::test_cli::run;
using nlrheo::test_cli::scratch;
using nlrheo::test_cli::slurp;

const std::string kScenes = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/";

nlohmann::json summary_of(const std::filesystem::path& out) {
  return nlohmann::json::parse(slurp(out / "summary.json"));
}

// The first line of a CSV file: its header (no comment lines before it, so numpy and pandas read
// the file as it is).
std::string header_of(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  return line;
}

TEST(Flow2DCli, SplitBottomWritesItsFieldsAndShearZone) {
  const auto out = scratch("split-bottom");
  // A coarse grid of the shipped scene: the outputs, not the accuracy, are checked here.
  const auto r = run("solve " + kScenes + "split_bottom.toml --set grid.n_r=60 --set grid.n_z=12 -o " +
                     out.string() + " --no-plot");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"field.csv", "surface.csv", "field.vtr", "summary.json"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  EXPECT_EQ(header_of(out / "field.csv"), "r,z,omega,I,mu,P,g");
  EXPECT_EQ(header_of(out / "surface.csv"), "r,omega_over_Omega");
  const auto j = summary_of(out);
  EXPECT_EQ(j["status"], "flowing");
  EXPECT_EQ(j["geometry"], "split_bottom");
  EXPECT_LT(j["shear_zone"]["r_c"].get<double>(), 40.0);  // the band leans inward from the split radius
  EXPECT_GT(j["shear_zone"]["W"].get<double>(), 0.0);
  EXPECT_LT(std::abs(j["torque"]["balance_error"].get<double>()), 1e-9);
  EXPECT_NE(r.out.find("surface shear zone: r_c ="), std::string::npos) << r.out;
}

// The iterative levels keep their preconditioner across Newton steps and build it again only
// after a long linear solve (docs/numerics.md#coupled-flows): the shipped scene builds it once;
// with Jacobi in place of BoomerAMG on ln g (PETSc's options) the linear solves grow long, the
// preconditioner is built again, and the flow is the same.
TEST(Flow2DCli, AKeptPreconditionerIsBuiltAgainAfterALongLinearSolve) {
  const std::string args = "solve " + kScenes + "split_bottom.toml --no-plot -o ";
  const auto kept = scratch("split-bottom-kept"), rebuilt = scratch("split-bottom-rebuilt");
  const char* env = std::getenv("PETSC_OPTIONS");
  const std::string saved = env != nullptr ? env : "";
  unsetenv("PETSC_OPTIONS");
  const auto a = run(args + kept.string());
  setenv("PETSC_OPTIONS", "-flow_fieldsplit_1_pc_type jacobi", 1);
  const auto b = run(args + rebuilt.string());
  if (env != nullptr) setenv("PETSC_OPTIONS", saved.c_str(), 1);
  else unsetenv("PETSC_OPTIONS");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const auto ja = summary_of(kept), jb = summary_of(rebuilt);
  const auto& fa = ja["solver"]["levels"].back();
  const auto& fb = jb["solver"]["levels"].back();
  ASSERT_EQ(fa["linear"], "iterative");
  ASSERT_EQ(fb["linear"], "iterative");
  EXPECT_EQ(fa["preconditioner_builds"], 1);
  EXPECT_GT(fb["preconditioner_builds"].get<int>(), 1);
  EXPECT_EQ(ja["solver"]["levels"].front()["preconditioner_builds"], 0);  // LU on the coarsest
  const double r_a = ja["shear_zone"]["r_c"].get<double>(), r_b = jb["shear_zone"]["r_c"].get<double>();
  EXPECT_NEAR(r_b, r_a, 1e-9 * r_a);
  EXPECT_NEAR(jb["shear_zone"]["W"].get<double>(), ja["shear_zone"]["W"].get<double>(), 1e-9 * r_a);
}

TEST(Flow2DCli, ChannelWritesFluxAndForces) {
  const auto out = scratch("channel");
  const auto r = run("solve " + kScenes + "channel.toml --set grid.n_y=40 --set grid.n_z=20 -o " +
                     out.string() + " --no-plot");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(header_of(out / "field.csv"), "y,z,u,I,mu,P");
  const auto j = summary_of(out);
  EXPECT_GT(j["flux"].get<double>(), 0.0);
  EXPECT_GT(j["u_surface_centre"].get<double>(), 0.0);
  // Smooth walls sliding everywhere carry mu_w P over the depth on each side (Taberlet et al.):
  // 2 mu_w phi cos(theta) h^2 / 2 per wall pair.
  const double expected = 0.1 * 0.6 * std::cos(20.0 * M_PI / 180) * 20.0 * 20.0;
  EXPECT_NEAR(j["force"]["sidewalls"].get<double>(), expected, 1e-3 * expected);
  EXPECT_LT(std::abs(j["force"]["balance_error"].get<double>()), 1e-9);
}

// Near its threshold the shipped channel's cold grid sequence fails (80 x 40 cells at 18
// degrees, measured) where the flow exists: the solve walks down from a steeper slope and finds
// the flow that a sweep continued down from 20 degrees finds, balanced (docs/numerics.md
// #coupled-flows).
TEST(Flow2DCli, AChannelNearItsThresholdIsReachedFromASteeperSlope) {
  const auto out = scratch("channel-18"), sweep = scratch("channel-sweep-18");
  const auto r = run("solve " + kScenes + "channel.toml --set channel.theta=18 --no-plot -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = summary_of(out);
  EXPECT_EQ(j["status"], "flowing");
  EXPECT_EQ(j["solver"]["method"].get<std::string>().rfind("slope_continuation from theta = ", 0), 0u)
      << j["solver"]["method"];
  EXPECT_LT(std::abs(j["force"]["balance_error"].get<double>()), 1e-9);
  const auto s =
      run("sweep " + kScenes +
          "channel.toml --param channel.theta --from 20 --to 18 --steps 9 --no-plot -o " + sweep.string());
  ASSERT_EQ(s.code, 0) << s.err;
  std::ifstream csv(sweep / "sweep.csv");
  std::string line, last;
  std::getline(csv, line);
  const std::size_t flux_column = std::count(line.begin(), line.begin() + line.find("flux"), ',');
  while (std::getline(csv, line))
    if (!line.empty()) last = line;
  std::stringstream row(last);
  std::string cell;
  for (std::size_t k = 0; k <= flux_column; ++k) std::getline(row, cell, ',');
  const double flux = j["flux"].get<double>();
  EXPECT_NEAR(std::stod(cell), flux, 1e-8 * flux) << last;
}

// A channel that no slope solves (one Newton step allowed) fails after one slope continuation:
// the solves inside it (the steeper channels, NGF's field) do not continue in the slope again,
// and the message says the steeper channels failed too.
TEST(Flow2DCli, AChannelThatNeverSolvesFailsAfterOneSlopeContinuation) {
  const auto out = scratch("channel-hopeless");
  const auto r =
      run("solve " + kScenes +
          "channel.toml --set grid.n_y=20 --set grid.n_z=10 --set solver.max_iterations=1 --no-plot -o " +
          out.string());
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("a steeper channel (theta up to 36) did not solve either"), std::string::npos)
      << r.err;
  const auto j = summary_of(out);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_LT(j["solver"]["newton_iterations"].get<int>(), 500);  // nested continuations: thousands
}

TEST(Flow2DCli, BadKeysAreRefusedNamingTheKey) {
  const std::string sb = kScenes + "split_bottom.toml", ch = kScenes + "channel.toml";
  const std::vector<BadInput> cases = {
      {sb + " --set split_bottom.R=30", "split_bottom.R = 30"},
      {sb + " --set split_bottom.R_i=45", "split_bottom.R_i = 45"},
      {sb + " --set split_bottom.Omega=-1", "split_bottom.Omega = -1"},
      {sb + " --set split_bottom.phi=1.5", "split_bottom.phi = 1.5"},
      {sb + " --set grid.n_r=2", "grid.n_r = 2"},
      {sb + " --set boundary.bottom.type=dirichlet --set boundary.bottom.g=0", "boundary.bottom.type"},
      {sb + " --set split_bottom.R_ss=3", "split_bottom.R_ss"},
      {sb + " --set split_bottom.drive=belt", "split_bottom.drive"},
      {sb + " --set split_bottom.drive=inner_cylinder", "split_bottom.R_i = 0"},
      {sb + " --set split_bottom.gravity=false --set split_bottom.P=-1", "split_bottom.P = -1"},
      {ch + " --set channel.theta=95", "channel.theta = 95"},
      {ch + " --set grid.n_y=41", "grid.n_y = 41"},
      {ch + " --set channel.sidewalls=glass", "channel.sidewalls"},
      {sb + " --set solver.linear=gmres", "solver.linear"},
      {ch + " --set rheology.nu=0", "rheology.nu = 0"},
      {ch + " --set boundary.base.type=dirichlet --set boundary.base.I=-1", "boundary.base.I = -1"},
  };
  expect_refused("solve", cases, " --no-plot -q");
}

TEST(Flow2DCli, AChannelBelowTheThresholdFailsSayingItCanRest) {
  // tan(14 deg) = 0.249 < mu_c = 0.267: rest is an answer the unknowns ln I cannot reach; the
  // failure (exit 3) names the threshold rather than only a residual.
  const auto out = scratch("channel-rest");
  const auto r =
      run("solve " + kScenes + "channel.toml --set channel.theta=14 --set grid.n_y=20 --set grid.n_z=10 -o " +
          out.string() + " --no-plot");
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("tan(theta) = 0.2493 <= mu_c = 0.267: the layer can rest"), std::string::npos)
      << r.err;
  // Steeper than the threshold, the same message does not appear whatever the outcome.
  const auto steep = run("solve " + kScenes + "channel.toml --set grid.n_y=20 --set grid.n_z=10 -o " +
                         scratch("channel-steep").string() + " --no-plot");
  EXPECT_EQ(steep.err.find("can rest"), std::string::npos) << steep.err;
}

TEST(Flow2DCli, GradientLawNeedsAnInnerCylinderInTheSplitBottom) {
  // The gradient law has no regular solution on an axis (docs/physics.md#coupled-flows).
  const auto scene = scratch("split-bottom-axis.toml");
  std::ofstream(scene) << "[scene]\ngeometry = \"split_bottom\"\n[rheology]\nlaw = \"power\"\nmu_c = 0.3819\n"
                          "b = 0.9377\nalpha = 1.0\nnu = 0.6\n[split_bottom]\nR_s = 20\nR = 30\nH = 6\n"
                          "Omega = 0.01\n[grid]\nn_r = 30\nn_z = 6\n";
  expect_refused("solve", {{scene.string(), "split_bottom.R_i = 0"}}, " --no-plot -q");
}

}  // namespace
