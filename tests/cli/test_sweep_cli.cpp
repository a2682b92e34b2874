// `nlrheo sweep` over two keys and of the coupled flows, and `nlrheo threshold` (docs/sweeps.md):
// the two-key table is the same to the byte with --jobs 1 and --jobs 2, its threshold rows and
// `threshold` land on the analytic incline threshold h_stop = (pi/2) sqrt(nu/(Y - 1)),
// Y = tan(theta)/mu_c (docs/physics.md#incline-threshold), coupled-flow sweeps give one row per
// value with the summary scalars, a field2d sweep's warm rows are its cold solves, and bad input
// is exit 2 with nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

namespace nlrheo::test_cli {
namespace {
namespace fs = std::filesystem;

const std::string kIncline = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/incline.toml";
const std::string kSplit = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/split_bottom.toml";
const std::string kChannel = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/channel.toml";
const std::string kBand = std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/field2d_shear_band.toml";
constexpr double kMuC = 0.267, kNu = 8.08;  // data/scenes/incline.toml

double h_stop(double theta_degrees) {
  const double Y = std::tan(theta_degrees * M_PI / 180) / kMuC;
  return M_PI / 2 * std::sqrt(kNu / (Y - 1));
}

// A CSV as maps from the header's names to the fields.
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& p) {
  std::istringstream in(slurp(p));
  std::vector<std::string> names;
  std::vector<std::map<std::string, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::string field;
    std::istringstream ls(line);
    while (std::getline(ls, field, ',')) f.push_back(field);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    if (names.empty()) {
      names = f;
      continue;
    }
    EXPECT_EQ(f.size(), names.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < f.size() && k < names.size(); ++k) row[names[k]] = f[k];
    rows.push_back(row);
  }
  return rows;
}

// Runs `args` once with -o `one` and once with --jobs 2 -o `two`; false (the run's stderr
// reported) when either exits non-zero.
bool run_jobs_1_and_2(const std::string& args, const fs::path& one, const fs::path& two) {
  for (const std::string& tail : {" -o " + one.string(), " --jobs 2 -o " + two.string()}) {
    const RunResult r = run(args + tail);
    if (r.code != 0) {
      ADD_FAILURE() << args << tail << ": exit " << r.code << "\n" << r.err;
      return false;
    }
  }
  return true;
}

const std::string kGrid =
    " --param incline.theta --from 17 --to 23 --steps 4 --param incline.h --from 4 --to 24 --steps 6 "
    "--set grid.n=201 --no-fit";

TEST(SweepTwoKeys, JobsTwoWritesTheSameTableAsJobsOneWithThresholdRowsAtHStop) {
  const fs::path one = scratch("grid-1"), two = scratch("grid-2");
  const RunResult a = run("sweep " + kIncline + kGrid + " --no-plot --jobs 1 -o " + one.string());
  ASSERT_EQ(a.code, 0) << a.err;
  const RunResult b = run("sweep " + kIncline + kGrid + " --jobs 2 -o " + two.string());
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(slurp(one / "sweep.csv"), slurp(two / "sweep.csv"));
  EXPECT_TRUE(fs::exists(two / "sweep.png")) << b.err;

  const auto rows = read_csv(one / "sweep.csv");
  const std::string header = slurp(one / "sweep.csv").substr(0, slurp(one / "sweep.csv").find('\n'));
  EXPECT_EQ(header.rfind("incline.theta,incline.h,status,Y,", 0), 0u) << header;
  std::map<double, int> points;  // per theta: the (non-threshold) values of h
  std::map<double, double> threshold;
  for (const auto& r : rows) {
    const double theta = std::stod(r.at("incline.theta")), h = std::stod(r.at("incline.h"));
    if (r.at("status") == "transition") threshold[theta] = h;
    else ++points[theta];
    // Continuation along h within a row: the row's values in order, the threshold where it belongs.
    if (r.at("status") == "flowing") {
      EXPECT_GT(h, h_stop(theta)) << theta;
    }
    if (r.at("status") == "static") {
      EXPECT_LT(h, h_stop(theta)) << theta;
    }
  }
  ASSERT_EQ(points.size(), 4u);
  for (const auto& [theta, n] : points) EXPECT_EQ(n, 6) << theta;
  ASSERT_EQ(threshold.size(), 4u);  // every row crosses h_stop between 4 and 24
  for (const auto& [theta, h] : threshold) EXPECT_NEAR(h / h_stop(theta), 1.0, 1e-4) << theta;
  const auto summary = nlohmann::json::parse(slurp(one / "sweep.json"));
  EXPECT_EQ(summary["params"], nlohmann::json({"incline.theta", "incline.h"}));
  EXPECT_EQ(summary["rows"]["transition"], 4);
}

TEST(SweepTwoKeys, BadInputIsRefusedBeforeAnythingIsWritten) {
  expect_refused(
      "sweep",
      {
          {kIncline + " --param incline.theta --from 17 --to 20 --steps 2 --param incline.h "
                      "--from 5 --to 9",
           "each key needs one --from, --to and --steps"},
          {kIncline + " --param incline.theta --param incline.h --values 1,2", "--values: one --param only"},
          {kIncline + " --param incline.h --from 5 --to 9 --steps 2 --param incline.h --from "
                      "5 --to 9 --steps 2",
           "the two keys must differ"},
          {kIncline + kGrid + " --jobs 0", "--jobs = 0: must be >= 1"},
          {kIncline + " --param incline.h --values 5,10 --jobs 2", "a one-key sweep"},
          {kIncline + " --param incline.theta --from 17 --to 20 --steps 2 --param incline.h "
                      "--from -5 --to 9 --steps 3",
           "at incline.theta = 17, incline.h = -5:"},
          {kIncline + " --param incline.theta --from 17 --to 20 --steps 100000000 --param "
                      "incline.h --from 5 --to 9 --steps 100000000",
           "--steps:"},
      });
}

TEST(Threshold, InclineBisectionLandsOnTheAnalyticHStopAndThetaStop) {
  const fs::path out = scratch("threshold");
  const double tol = 1e-4;
  RunResult r = run("threshold " + kIncline + " --param incline.h --tol 1e-4 -q -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  auto rows = read_csv(out / "threshold.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NEAR(std::stod(rows[0].at("incline.h")), h_stop(17.7649), tol);
  EXPECT_LE(std::stod(rows[0].at("half_width")), tol);
  EXPECT_EQ(rows[0].at("flowing"), "above");

  // theta_stop(h): tan(theta_stop) = mu_c (1 + nu (pi / 2h)^2) at h = 20, from --lo/--hi.
  r = run("threshold " + kIncline + " --param incline.theta --lo 10 --hi 30 --tol 1e-6 -q -o " +
          out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  rows = read_csv(out / "threshold.csv");
  const double theta_stop = std::atan(kMuC * (1 + kNu * std::pow(M_PI / 40, 2))) * 180 / M_PI;
  EXPECT_NEAR(std::stod(rows.at(0).at("incline.theta")), theta_stop, 1e-6);
}

TEST(Threshold, CurveOverASecondKeyFollowsHStopOfThetaWithAnyJobs) {
  const fs::path one = scratch("curve-1"), two = scratch("curve-2");
  const std::string args =
      "threshold " + kIncline +
      " --param incline.h --param2 incline.theta --values 16,18,20,25 --tol 1e-5 -q --no-plot";
  ASSERT_TRUE(run_jobs_1_and_2(args, one, two));
  EXPECT_EQ(slurp(one / "threshold.csv"), slurp(two / "threshold.csv"));
  const auto rows = read_csv(one / "threshold.csv");
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& row : rows)
    EXPECT_NEAR(std::stod(row.at("incline.h")), h_stop(std::stod(row.at("incline.theta"))), 1e-5);
}

TEST(Threshold, RefusesScenesWithoutAThresholdAndBadOptions) {
  expect_refused("threshold",
                 {
                     {"--param cell.Y_b", "no static/flowing threshold"},  // the walls impose I > 0
                     {kIncline + " --param incline.h --lo 1 --hi 5", "both static"},
                     {kIncline + " --param incline.h --lo 5 --hi 1", "--lo must be < --hi"},
                     {kIncline + " --param incline.h --tol 0", "--tol = 0: must be > 0"},
                     {kIncline + " --param incline.hh", "did you mean 'incline.h'"},
                     {kSplit + " --param split_bottom.H", "1D geometries"},
                 });
}

TEST(SweepCoupledFlows, SplitBottomRowsCarryTheShearZoneAndContinueFromTheLastValue) {
  const fs::path out = scratch("split-sweep");
  const RunResult r =
      run("sweep " + kSplit +
          " --param split_bottom.H --values 10,12 --set grid.n_r=48 --set grid.n_z=12 --no-plot -q -o " +
          out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = read_csv(out / "sweep.csv");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("status"), "flowing");
    EXPECT_GT(std::stod(row.at("torque_driven")), 0);
    EXPECT_LT(std::stod(row.at("r_c")), 40.0);  // the zone moves inward from the split as H grows
  }
  EXPECT_EQ(rows[1].at("method"), "continuation");
  // Deeper layers: wider surface shear zone, centre further in (Fenistein & van Hecke 2003).
  EXPECT_GT(std::stod(rows[1].at("W")), std::stod(rows[0].at("W")));
  EXPECT_LT(std::stod(rows[1].at("r_c")), std::stod(rows[0].at("r_c")));
}

TEST(SweepCoupledFlows, ChannelRowsCarryFluxAndIndependentSolvesAgreeWithContinuation) {
  const fs::path one = scratch("channel-1"), two = scratch("channel-2");
  const std::string args =
      "sweep " + kChannel +
      " --param channel.theta --values 19,20,21 --set grid.n_y=20 --set grid.n_z=10 --no-plot -q";
  ASSERT_TRUE(run_jobs_1_and_2(args, one, two));
  const auto a = read_csv(one / "sweep.csv"), b = read_csv(two / "sweep.csv");
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (const char* c : {"flux", "u_surface_centre", "force_driving", "force_base", "force_sidewalls"})
      EXPECT_NEAR(std::stod(a[k].at(c)), std::stod(b[k].at(c)), 1e-8 * std::fabs(std::stod(b[k].at(c)))) << c;
    EXPECT_NE(b[k].at("method"), "continuation");  // --jobs 2: each value from the built-in guess
    if (k > 0) {
      EXPECT_GT(std::stod(a[k].at("flux")), std::stod(a[k - 1].at("flux")));
    }
  }
  EXPECT_EQ(a[1].at("method"), "continuation");
  expect_refused("sweep", {{kChannel + " --param channel.theta --values 20,95", "channel.theta = 95"},
                           {kChannel + " --param channel.theta --values 20 --no-fit", "no sinh fit"}});
}

// A field2d sweep (docs/sweeps.md#field2d): the warm-started rows are the cold solves of
// `nlrheo solve` at the same value (to the solver's tolerance, far below the change between
// values), --jobs 2's cold rows agree, and a longer non-local length spreads the band.
TEST(SweepField2D, WarmRowsAreTheColdSolvesAtTheSameValue) {
  const fs::path one = scratch("band-sweep-1"), two = scratch("band-sweep-2"), cold = scratch("band-solve");
  const std::string grid = " --set grid.n_x=41 --set grid.n_z=20";
  const std::string args =
      "sweep " + kBand + " --param rheology.nu --values 2,2.5,3" + grid + " --no-plot -q";
  ASSERT_TRUE(run_jobs_1_and_2(args, one, two));
  const auto a = read_csv(one / "sweep.csv"), b = read_csv(two / "sweep.csv");
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(a[1].at("method"), "warm+newton");
  EXPECT_EQ(a[2].at("method"), "warm+newton");
  EXPECT_NE(b[2].at("method"), "warm+newton");  // --jobs 2: each value cold
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].at("status"), "flowing");
    for (const char* c : {"I_min", "I_max", "I_mean"})
      EXPECT_NEAR(std::stod(a[k].at(c)), std::stod(b[k].at(c)), 1e-9 * std::stod(b[k].at(c)))
          << c << " " << k;
  }
  // The last value solved by `nlrheo solve`, cold.
  const RunResult r = run("solve " + kBand + grid + " --set rheology.nu=3 --no-plot -q -o " + cold.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(slurp(cold / "summary.json"));
  const double I_max = s["ranges"]["I"]["max"], I_min = s["ranges"]["I"]["min"];
  EXPECT_NEAR(std::stod(a[2].at("I_max")), I_max, 1e-9 * I_max);
  EXPECT_NEAR(std::stod(a[2].at("I_min")), I_min, 1e-9 * I_min);
  // nu = 2 -> 3: the creeping side sees more of the band (its minimum I rises by far more than 1e-9).
  EXPECT_GT(std::stod(a[2].at("I_min")), 1.01 * std::stod(a[0].at("I_min")));
  const nlohmann::json j = nlohmann::json::parse(slurp(one / "sweep.json"));
  EXPECT_EQ(j["geometry"], "field2d");
  EXPECT_EQ(j["rows"]["flowing"], 3);
  EXPECT_TRUE(j["continuation"].get<bool>());
  expect_refused("sweep",
                 {{kBand + " --param rheology.nu --values 2,-1", "rheology.nu = -1"},
                  {kBand + " --param rheology.nu --values 2 --no-fit", "no sinh fit"},
                  {kBand + " --param rheology.nu --from 1 --to 2 --steps 2 --param rheology.b --from 1 "
                           "--to 2 --steps 2",
                   "two keys"}});
}

// A field2d sweep keeps one Newton's PETSc objects from value to value (Solver2DContext): a value
// on another grid gets its own, so the sweep 41, 21, 41 nodes across gives its first row again.
TEST(SweepField2D, AValueOnAnotherGridGetsSolverObjectsOfItsOwn) {
  const fs::path out = scratch("band-grid-sweep");
  RunResult r = run("sweep " + kBand +
                    " --param grid.n_x --values 41,21,41 --set grid.n_z=20 --no-plot -q -o " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = read_csv(out / "sweep.csv");
  ASSERT_EQ(a.size(), 3u);
  for (const char* c : {"status", "method", "newton_iterations", "krylov_iterations", "residual_norm",
                        "I_min", "I_max", "I_mean", "u_min", "u_max"})
    EXPECT_EQ(a[2].at(c), a[0].at(c)) << c;
  EXPECT_NE(a[1].at("I_max"), a[0].at("I_max"));  // the coarser grid's solution is another
}

}  // namespace
}  // namespace nlrheo::test_cli
