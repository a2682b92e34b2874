// The DEM incline (nlrheo/dem/incline.hpp): momentum balance, stopping and flowing layers,
// bit-for-bit resume, and its scene keys. Small layers (h = 8 d, L_x = 10 d: ~80 grains) at
// k_n = 1e3 rho g h d and 20 steps per contact, so each run takes seconds.
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "job_helpers.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/dem/incline.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem {
namespace {

using testing::fresh_dir;
using testing::job;
using testing::slurp;
namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

const std::string kScene = R"([scene]
geometry = "incline"
[dem]
mu_p = 0.4
kn_over_P = 1e3
n_c = 20
seed = 3
[incline]
theta = 24
h = 8
L_x = 10
stop_time = 10
[walls]
spacing = 1.2
roughness = 0.9
[run]
t_transient = 60
t_average = 60
sample_every = 0.25
checkpoint_every = 0
[measure]
blocks = 10
)";

fs::path scene_file(const std::string& name, const std::string& text = kScene) {
  const fs::path dir = fresh_dir(name + "_scene");
  fs::create_directories(dir);
  io::write_file_atomic(dir / "scene.toml", text);
  return dir / "scene.toml";
}

nlohmann::json run_json(const fs::path& out) { return nlohmann::json::parse(slurp(out / "run.json")); }

const std::vector<double>& column(const io::CsvTable& t, const std::string& name) {
  for (std::size_t k = 0; k < t.names.size(); ++k)
    if (t.names[k] == name) return t.columns[k];
  throw std::runtime_error("no column " + name);
}

// Steady flow down the incline: the weight fixes both stresses at every depth (sigma_zz =
// rho g cos theta int phi dz above, sigma_xz the same with sin theta), so their ratio in the
// bulk is tan theta, whatever the rheology; the measured ratio must agree within 3 block errors
// (and the error must be small enough for that to be a test: below 0.02, from 150 time units).
TEST(Incline, BulkStressRatioIsTanTheta) {
  const fs::path out = fresh_dir("incline_ratio");
  const auto r = run_dem_job(job(scene_file("ratio"), out, {"run.t_average=150"}));
  ASSERT_TRUE(r.completed);
  const auto j = run_json(out)["incline"];
  ASSERT_TRUE(j["flowing"].get<bool>()) << j.dump(1);
  const double ratio = j["stress_ratio"]["mean"], err = j["stress_ratio"]["stderr"];
  const double tan_theta = std::tan(24 * kPi / 180);
  EXPECT_DOUBLE_EQ(j["stress_ratio"]["tan_theta"].get<double>(), tan_theta);
  EXPECT_GT(err, 0);
  EXPECT_LT(err, 0.02);
  EXPECT_NEAR(ratio, tan_theta, 3 * err) << "ratio " << ratio << " +- " << err;
  // sigma_zz is the weight above: rho g cos theta times the integral of phi from z to the
  // surface (vertical momentum balance; the flow does not accelerate in z). Summed over the
  // bulk slabs, within 8 % (the block errors of single slabs are 4-5 %).
  const auto csv = io::read_csv(out / "profiles.csv");
  EXPECT_FALSE(column(csv, "I").empty());
  EXPECT_GT(j["flow_rate"]["mean"].get<double>(), 0);
  const auto& z = column(csv, "z");
  const auto& phi = column(csv, "phi");
  const auto& szz = column(csv, "sigma_zz");
  const double bin = z[1] - z[0], zs = j["surface_height"];
  double sum_s = 0, sum_w = 0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (z[k] < 1 || z[k] > zs - 2) continue;
    double w = 0.5 * phi[k] * bin;
    for (std::size_t q = k + 1; q < z.size(); ++q) w += phi[q] * bin;
    sum_w += std::cos(24 * kPi / 180) * w;
    sum_s += szz[k];
  }
  EXPECT_GT(sum_w, 0);
  EXPECT_NEAR(sum_s / sum_w, 1.0, 0.08);
}

// Well below the stopping angle (tan 10 deg = 0.18 < mu_s ~ 0.27 of these grains) the layer
// comes to rest; well above (28 deg) it keeps flowing.
TEST(Incline, StopsWellBelowAndFlowsWellAbove) {
  const fs::path low = fresh_dir("incline_low"), high = fresh_dir("incline_high");
  const fs::path scene = scene_file("stop");
  ASSERT_TRUE(run_dem_job(job(scene, low, {"incline.theta=10"})).completed);
  ASSERT_TRUE(run_dem_job(job(scene, high, {"incline.theta=28"})).completed);
  const auto jl = run_json(low)["incline"], jh = run_json(high)["incline"];
  EXPECT_TRUE(jl["stopped"].get<bool>()) << jl.dump(1);
  EXPECT_FALSE(jl["flowing"].get<bool>());
  EXPECT_LT(jl["kinetic_energy_per_grain"]["last"].get<double>(), 1e-4);
  EXPECT_FALSE(jh["stopped"].get<bool>()) << jh.dump(1);
  EXPECT_GT(jh["kinetic_energy_per_grain"]["mean"].get<double>(), 1e-2);
  EXPECT_GT(jh["flow_rate"]["mean"].get<double>(), 10 * std::fabs(jl["flow_rate"]["mean"].get<double>()));
}

// A run interrupted inside the averaging window (after the change of angle of the stopping
// protocol) and resumed on two threads ends bit for bit where the uninterrupted run ends.
TEST(Incline, ResumeIsBitIdentical) {
  const std::vector<std::string> sets{"incline.theta_start=26", "incline.t_start=2",   "run.t_transient=3",
                                      "run.t_average=5",        "incline.stop_time=1", "run.sample_every=0.1",
                                      "measure.blocks=5"};
  const fs::path scene = scene_file("resume");
  const fs::path full = fresh_dir("incline_full"), part = fresh_dir("incline_part");
  ASSERT_TRUE(run_dem_job(job(scene, full, sets)).completed);
  auto o2 = job(scene, part, sets);
  o2.interrupt_at_step = 4321;  // dt ~ 8.8e-4: t ~ 3.8, inside the window and between samples
  const auto r2 = run_dem_job(o2);
  ASSERT_FALSE(r2.completed);
  const auto ck = read_checkpoint(part / kCheckpointFile);
  ASSERT_TRUE(ck.averaging);
  EXPECT_FALSE(ck.geometry_state.empty());  // the stop monitor is kept
  DemJobOptions o3;
  o3.resume = part;
  o3.progress = false;
  o3.plot = false;
  o3.threads = 2;
  ASSERT_TRUE(run_dem_job(o3).completed);
  const auto a = read_checkpoint(full / kCheckpointFile), b = read_checkpoint(part / kCheckpointFile);
  testing::expect_same_grains(a.state, b.state);
  EXPECT_EQ(a.geometry_state, b.geometry_state);
  EXPECT_EQ(slurp(full / "profiles.csv"), slurp(part / "profiles.csv"));
  EXPECT_EQ(run_json(full)["incline"].dump(), run_json(part)["incline"].dump());
  EXPECT_EQ(slurp(full / "final.data"), slurp(part / "final.data"));
}

// The prepared layer: N from h and L_x, a base of glued grains under z = 0 and no top wall.
TEST(Incline, PackingHasABaseAndNoLid) {
  ParamReader p = ParamReader::from_string(kScene, "incline");
  const InclineScene s = read_incline_scene(p);
  const State st = prepare_incline_packing(s);
  EXPECT_EQ(st.n_top, 0u);
  EXPECT_EQ(st.n_free, static_cast<std::size_t>(std::llround(0.81 * 10 * 8 / mean_grain_area(0.2))));
  EXPECT_DOUBLE_EQ(st.Lx, 10);
  for (std::size_t q = st.n_free; q < st.size(); ++q) EXPECT_LE(st.z[q] + st.r[q], 1e-12);
  for (std::size_t q = 0; q < st.n_free; ++q) EXPECT_GT(st.z[q] - st.r[q], 0);
  // Gravity: m g (sin theta, -cos theta) on free grains only.
  const GravityLoad g = gravity_load(st, 30);
  EXPECT_DOUBLE_EQ(g.fx[0], disk_mass(st.r[0]) * std::sin(kPi / 6));
  EXPECT_DOUBLE_EQ(g.fz[0], -disk_mass(st.r[0]) * std::cos(kPi / 6));
  EXPECT_EQ(g.fx[st.n_free], 0.0);
}

void expect_incline_error(const std::vector<std::string>& sets, const std::string& key) {
  const fs::path out = fresh_dir("incline_bad");
  try {
    (void)run_dem_job(job(scene_file("bad"), out, sets));
    ADD_FAILURE() << "accepted " << sets.back();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out)) << sets.back();
}

TEST(Incline, BadKeysNameTheKeyAndWriteNothing) {
  expect_incline_error({"incline.theta=0"}, "incline.theta");
  expect_incline_error({"incline.theta=75"}, "incline.theta");
  expect_incline_error({"incline.L_x=2"}, "incline.L_x");
  expect_incline_error({"incline.h=1"}, "incline.h");
  expect_incline_error({"dem.N=50"}, "incline.h");  // both given
  expect_incline_error({"incline.theta_start=25"}, "incline.t_start");
  expect_incline_error({"incline.theta_start=25", "incline.t_start=100"}, "incline.t_start");
  expect_incline_error({"incline.stop_ke=0"}, "incline.stop_ke");
  expect_incline_error({"incline.stop_time=100"}, "incline.stop_time");
  expect_incline_error({"cell.H=10"}, "cell.H");
  expect_incline_error({"walls.U_w=1"}, "walls.U_w");
  expect_incline_error({"buffer.g=0.1"}, "buffer.g");
  expect_incline_error({"scene.geometry=chute"}, "scene.geometry");
  expect_incline_error({"incline.thetaa=3"}, "incline.thetaa");
}

}  // namespace
}  // namespace nlrheo::dem
