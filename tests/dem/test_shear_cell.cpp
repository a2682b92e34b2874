// The shear cell through the job (run_dem_job): wall stress, bulk stress and velocity profile,
// restart bit-identity, thread count and kernel width, forcing, wall control, LAMMPS data round
// trip. The scene's checks are in test_shear_cell_scene.cpp.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/dem/lammps_data.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/io/output.hpp"

#include "helpers.hpp"
#include "job_helpers.hpp"

namespace nlrheo::dem {
namespace {

namespace fs = std::filesystem;
using namespace testing;  // the tiny cell and its helpers (helpers.hpp, job_helpers.hpp)

std::vector<double> column(const io::CsvTable& t, const std::string& name) {
  for (std::size_t k = 0; k < t.names.size(); ++k)
    if (t.names[k] == name) return t.columns[k];
  ADD_FAILURE() << "no column " << name;
  return {};
}

TEST(ShearCell, WallAndBulkStressAndLinearProfile) {
  const fs::path out = fresh_dir("steady");
  const auto r = run_dem_job(tiny(out));
  ASSERT_TRUE(r.completed);
  for (const char* f : {"profiles.csv", "run.json", "checkpoint.bin", "final.data"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const auto& w = r.summary["walls"];
  // The bound: time-averaged normal stress on the top wall within 2 % of P_w = 1.
  constexpr double kWallTol = 0.02;
  EXPECT_NEAR(w["normal_stress_top_every_step"].get<double>(), 1.0, kWallTol);

  const auto t = io::read_csv(out / "profiles.csv");
  const auto z = column(t, "z"), szz = column(t, "sigma_zz"), u = column(t, "u_x"), ue = column(t, "u_x_err");
  const double half_H = 5.0;  // dem_tiny: H = 10
  // Bulk sigma_zz transmits P_w (no buffer forcing): within 3 % (sampling noise ~1 %).
  double s = 0;
  int n = 0;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) < half_H) {
      s += szz[k];
      ++n;
    }
  constexpr double kBulkStressTol = 0.03;
  EXPECT_NEAR(s / n, 1.0, kBulkStressTol);

  // Without buffers the bulk profile is linear: weighted least-squares line, reduced chi^2.
  double S = 0, Sz = 0, Szz = 0, Su = 0, Szu = 0;
  std::vector<std::size_t> idx;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) < half_H && ue[k] > 0) {
      const double wgt = 1 / (ue[k] * ue[k]);
      S += wgt;
      Sz += wgt * z[k];
      Szz += wgt * z[k] * z[k];
      Su += wgt * u[k];
      Szu += wgt * z[k] * u[k];
      idx.push_back(k);
    }
  const double D = S * Szz - Sz * Sz;
  const double b = (S * Szu - Sz * Su) / D, a = (Szz * Su - Sz * Szu) / D;
  double chi2 = 0;
  for (auto k : idx) chi2 += std::pow((u[k] - a - b * z[k]) / ue[k], 2);
  const double red = chi2 / static_cast<double>(idx.size() - 2);
  std::printf("bulk: <sigma_zz> = %.4f, top wall %.4f; line slope %.4f, reduced chi2 %.2f\n", s / n,
              w["normal_stress_top_every_step"].get<double>(), b, red);
  // Neighbouring slabs (0.5 d) see the same grains, so their errors are correlated and chi^2
  // per degree of freedom of a true line sits below 1; a shear band or a plug gives > 5.
  constexpr double kMaxReducedChi2 = 3.0;
  EXPECT_LT(red, kMaxReducedChi2);
  EXPECT_GT(b, 0.0);  // top wall moves +x

  // profiles_blocks.csv holds the blocks behind u_x and u_x_err: their mean and standard error.
  const auto tb = io::read_csv(out / "profiles_blocks.csv");
  ASSERT_EQ(column(tb, "z"), z);
  std::vector<std::vector<double>> blocks;
  for (std::size_t c = 0; c < tb.names.size(); ++c)
    if (tb.names[c].rfind("u_x_block", 0) == 0) blocks.push_back(tb.columns[c]);
  ASSERT_EQ(blocks.size(), static_cast<std::size_t>(r.summary["averaging"]["blocks"].get<int>()));
  for (std::size_t k = 0; k < z.size(); ++k) {
    double m = 0, q = 0;
    int nf = 0;
    for (const auto& bk : blocks)
      if (std::isfinite(bk[k])) m += bk[k], ++nf;
    if (nf < 2) continue;
    m /= nf;
    for (const auto& bk : blocks)
      if (std::isfinite(bk[k])) q += (bk[k] - m) * (bk[k] - m);
    EXPECT_NEAR(m, u[k], 1e-14 * (1 + std::fabs(u[k])));
    EXPECT_NEAR(std::sqrt(q / (nf - 1) / nf), ue[k], 1e-13 * (1 + ue[k]));
  }
}

TEST(ShearCell, ResumeIsBitIdentical) {
  const std::vector<std::string> sets{"run.steps=3000", "run.t_transient=0.2", "run.sample_every=0.05",
                                      "measure.blocks=5"};
  const fs::path full = fresh_dir("full"), part = fresh_dir("part");
  const fs::path scene = tiny_variant("steps", "t_average = 30", "");  // run.steps instead
  auto o1 = tiny(full, sets);
  o1.scene = scene;
  ASSERT_TRUE(run_dem_job(o1).completed);

  auto o2 = tiny(part, sets);
  o2.scene = scene;
  o2.interrupt_at_step = 1700;  // inside the averaging window, between samples
  const auto r2 = run_dem_job(o2);
  ASSERT_FALSE(r2.completed);
  EXPECT_EQ(r2.steps_done, 1700u);
  // An interrupted run leaves only its checkpoint.
  EXPECT_TRUE(fs::exists(part / kCheckpointFile));
  EXPECT_FALSE(fs::exists(part / "profiles.csv"));
  EXPECT_FALSE(fs::exists(part / "run.json"));

  DemJobOptions o3;
  o3.resume = part;
  o3.progress = false;
  o3.plot = false;
  o3.threads = 2;  // results do not depend on the thread count
  const auto r3 = run_dem_job(o3);
  ASSERT_TRUE(r3.completed);
  EXPECT_EQ(r3.steps_done, 3000u);

  const auto a = read_checkpoint(full / kCheckpointFile), b = read_checkpoint(part / kCheckpointFile);
  expect_same_grains(a.state, b.state);
  EXPECT_EQ(a.state.top_vz, b.state.top_vz);
  EXPECT_EQ(slurp(full / "profiles.csv"), slurp(part / "profiles.csv"));
}

TEST(ShearCell, StateRestartThroughSystemIsBitIdentical) {
  ParamReader p = ParamReader::from_file(kTiny);
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  System a(prepare_packing(sc), contact_params(sc), drive(sc));
  a.advance(1500);
  System b(a.state(), contact_params(sc), drive(sc));  // as if restored from a checkpoint
  a.advance(1500);
  b.advance(1500);
  for (std::size_t k = 0; k < a.state().size(); ++k) {
    ASSERT_EQ(a.state().x[k], b.state().x[k]);
    ASSERT_EQ(a.state().vz[k], b.state().vz[k]);
  }
}

TEST(ShearCell, ResultsDoNotDependOnThreadCount) {
  // Walls, friction and buffer forcing, through several list rebuilds (grains re-sorted at
  // each): every thread count must give the same bits.
  ParamReader p = ParamReader::from_file(kTiny);
  p.apply_override("buffer.g=0.3");
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  const State s0 = prepare_packing(sc);
  System one(s0, contact_params(sc), drive(sc), 1);
  one.advance(2500);
  for (int threads : {2, 3}) {
    System many(s0, contact_params(sc), drive(sc), threads);
    many.advance(1000);
    many.advance(1500);
    const auto& a = one.state();
    const auto& b = many.state();
    for (std::size_t k = 0; k < a.size(); ++k) {
      ASSERT_EQ(a.x[k], b.x[k]) << threads << " threads, grain " << k;
      ASSERT_EQ(a.z[k], b.z[k]) << threads << " threads, grain " << k;
      ASSERT_EQ(a.vx[k], b.vx[k]) << threads << " threads, grain " << k;
      ASSERT_EQ(a.w[k], b.w[k]) << threads << " threads, grain " << k;
      ASSERT_EQ(a.fz[k], b.fz[k]) << threads << " threads, grain " << k;
    }
    EXPECT_EQ(a.top_vz, b.top_vz);
    EXPECT_EQ(a.sum_top_fz, b.sum_top_fz);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t k = 0; k < a.history.size(); ++k) EXPECT_EQ(a.history[k].xi, b.history[k].xi);
  }
}

TEST(ShearCell, ResultsDoNotDependOnKernelWidth) {
  // Every instruction set this CPU runs (the pair and gather loops, 2 to 8 lanes) must
  // give the same bits, with friction, walls and forcing, with and without friction, and with
  // the tangential dashpot; the baseline is always among them, so this never depends on which
  // path the machine takes.
  const std::vector<std::string> isas = kernel_isas();
  ASSERT_FALSE(isas.empty());
  const std::string chosen = kernel_isa();
  EXPECT_EQ(chosen, isas.front());
  for (const char* mu : {"dem.mu_p=0.4", "dem.mu_p=0", "dem.damp_t=0.5"}) {
    ParamReader p = ParamReader::from_file(kTiny);
    p.apply_override("buffer.g=0.3");
    p.apply_override(mu);
    const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
    const State s0 = prepare_packing(sc);
    std::vector<State> out;
    for (const auto& isa : isas) {
      ASSERT_TRUE(select_kernel_isa(isa)) << isa;
      System sys(s0, contact_params(sc), drive(sc), 2);
      sys.advance(2000);
      out.push_back(sys.state());
    }
    ASSERT_TRUE(select_kernel_isa(chosen));
    for (std::size_t q = 1; q < out.size(); ++q) {
      const State& a = out.front();
      const State& b = out[q];
      for (std::size_t k = 0; k < a.size(); ++k) {
        ASSERT_EQ(a.x[k], b.x[k]) << isas[q] << " vs " << isas[0] << ", " << mu << ", grain " << k;
        ASSERT_EQ(a.z[k], b.z[k]) << isas[q] << ", grain " << k;
        ASSERT_EQ(a.vz[k], b.vz[k]) << isas[q] << ", grain " << k;
        ASSERT_EQ(a.w[k], b.w[k]) << isas[q] << ", grain " << k;
        ASSERT_EQ(a.fz[k], b.fz[k]) << isas[q] << ", grain " << k;
      }
      EXPECT_EQ(a.top_vz, b.top_vz) << isas[q];
      ASSERT_EQ(a.history.size(), b.history.size()) << isas[q];
      for (std::size_t k = 0; k < a.history.size(); ++k) EXPECT_EQ(a.history[k].xi, b.history[k].xi);
    }
  }
  EXPECT_FALSE(select_kernel_isa("no-such-isa"));
}

TEST(ShearCell, BufferForcingIsTheGaussianForce) {
  // Grains apart from each other and from the walls feel only the buffer forcing,
  // f_z = m g [-exp(-(z - z_c)^2/2) + exp(-(z + z_c)^2/2)]: exactly that (the same operations),
  // at every height, on every instruction set of this CPU.
  using testing::Grain;
  constexpr double kG = 0.7, kZc = 6.0, kR = 0.45;
  std::vector<Grain> grains;
  std::vector<double> zs;
  for (int k = 0; k < 41; ++k) zs.push_back(-20.0 + 1.013 * k);
  for (std::size_t k = 0; k < zs.size(); ++k)
    grains.push_back({1.0 + 2.0 * static_cast<double>(k % 5), zs[k] + 0.3 * static_cast<double>(k % 5), kR});
  grains.push_back({1.0, -60.0, 0.5, 0, 0, 0, GrainType::kBottomWall});
  grains.push_back({1.0, 60.0, 0.5, 0, 0, 0, GrainType::kTopWall});
  const State s0 = testing::make_state(grains, 10.0);
  Drive d;
  d.mode = WallMode::kVelocity;
  d.P_w = 0;
  d.g = kG;
  d.z_c = kZc;
  const std::string chosen = kernel_isa();
  for (const auto& isa : kernel_isas()) {
    ASSERT_TRUE(select_kernel_isa(isa));
    System sys(s0, ContactParams{}, d, 1);
    const State& s = sys.state();
    for (std::size_t k = 0; k < s.n_free; ++k) {
      const double z = s.z[k], m = disk_mass(s.r[k]);
      double fs = 0;  // the kernel drops a Gaussian beyond 9 d of its centre
      if (std::fabs(z - kZc) < 9) fs -= std::exp(-0.5 * (z - kZc) * (z - kZc));
      if (std::fabs(z + kZc) < 9) fs += std::exp(-0.5 * (z + kZc) * (z + kZc));
      const double want = m * kG * fs;
      EXPECT_EQ(s.fz[k], want) << isa << ", z = " << z;
      EXPECT_EQ(s.fx[k], 0.0);
    }
  }
  ASSERT_TRUE(select_kernel_isa(chosen));
}

TEST(ShearCell, StressControlledWallsCarryTau) {
  const fs::path out = fresh_dir("stress");
  DemJobOptions o = tiny(out, {"run.t_transient=20", "run.t_average=20", "buffer.g=0.2"});
  o.scene = tiny_variant("stress", "U_w = 0.5", "tau = 0.35");
  const auto r = run_dem_job(o);
  ASSERT_TRUE(r.completed);
  const auto& w = r.summary["walls"];
  EXPECT_EQ(w["mode"], "stress");
  // Free walls in x: the grains carry the applied shear stress up to the walls' acceleration
  // over the window, M dV/(T L_x): the walls of this small cell still speed up by ~0.3 over
  // T = 20 (M ~ 8, L_x ~ 10.5), i.e. ~0.01-0.03 of stress.
  constexpr double kTauTol = 0.035;
  EXPECT_NEAR(w["shear_stress_top_every_step"].get<double>(), 0.35, kTauTol);
  EXPECT_NEAR(w["shear_stress_bottom_every_step"].get<double>(), 0.35, kTauTol);
  // tau/P_w = 0.35 is above mu_c = 0.267: the cell flows, walls in opposite directions.
  EXPECT_GT(w["velocity_top"]["mean"].get<double>(), 0.0);
  EXPECT_LT(w["velocity_bottom"]["mean"].get<double>(), 0.0);
  std::printf("stress control: top shear %.4f, bottom %.4f, wall speeds %.4f %.4f\n",
              w["shear_stress_top_every_step"].get<double>(),
              w["shear_stress_bottom_every_step"].get<double>(), w["velocity_top"]["mean"].get<double>(),
              w["velocity_bottom"]["mean"].get<double>());
}

// Mid-plane of the two wall surfaces, and each wall's surface (mean over its grains).
double wall_mid_plane(const State& st) {
  double bottom = 0, top = 0;
  for (std::size_t p = st.n_free; p < st.n_free + st.n_bottom; ++p) bottom += st.z[p] + st.r[p];
  for (std::size_t p = st.n_free + st.n_bottom; p < st.size(); ++p) top += st.z[p] - st.r[p];
  return 0.5 * (bottom / static_cast<double>(st.n_bottom) + top / static_cast<double>(st.n_top));
}

TEST(ShearCell, BothWallsCarryTheLoadAndKeepTheCellCentred) {
  // The packing settles into a gap other than the nominal H + 2 Delta. With the bottom wall
  // fixed, the mid-plane then sits off z = 0, where the buffer forcing is centred; with both
  // walls loaded it stays at 0 and both walls carry P_w.
  const std::vector<std::string> sets{"run.t_transient=20", "run.t_average=20", "buffer.g=0.5"};
  auto with = [&](const std::string& control) {
    const fs::path out = fresh_dir("normal_" + control);
    std::vector<std::string> s = sets;
    s.push_back("walls.normal_control=" + control);
    const auto r = run_dem_job(tiny(out, s));
    EXPECT_TRUE(r.completed);
    return std::make_pair(r.summary, read_checkpoint(out / kCheckpointFile).state);
  };
  const auto [top_only, st_top] = with("top");
  const auto [both, st_both] = with("both");
  const double mid_top = wall_mid_plane(st_top), mid_both = wall_mid_plane(st_both);
  std::printf("mid-plane: top-only %.3f, both %.3f; gap %.3f\n", mid_top, mid_both,
              both["walls"]["final_gap"].get<double>());
  EXPECT_GT(std::fabs(mid_top), 0.2);  // the set-up this option exists for
  EXPECT_LT(std::fabs(mid_both), 0.05);
  // run.json reports the mid-plane (wall surfaces) and the control.
  EXPECT_NEAR(top_only["walls"]["final_mid_plane"].get<double>(), mid_top, 1e-9);
  EXPECT_NEAR(both["walls"]["final_mid_plane"].get<double>(), mid_both, 1e-9);
  EXPECT_EQ(both["walls"]["normal_control"], "both");
  EXPECT_EQ(top_only["walls"]["normal_control"], "top");
  for (const char* w : {"normal_stress_top", "normal_stress_bottom"})
    EXPECT_NEAR(both["walls"][w]["mean"].get<double>(), 1.0, 0.05) << w;

  // Bit-identical for any thread count and through a restart, as with one loaded wall.
  ParamReader p = ParamReader::from_file(kTiny);
  p.apply_override("buffer.g=0.5");
  p.apply_override("walls.normal_control=both");
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  System a(prepare_packing(sc), contact_params(sc), drive(sc), 1);
  a.advance(1200);
  System b(a.state(), contact_params(sc), drive(sc), 2);
  a.advance(800);
  b.advance(800);
  for (std::size_t k = 0; k < a.state().size(); ++k) {
    ASSERT_EQ(a.state().z[k], b.state().z[k]) << k;
    ASSERT_EQ(a.state().vx[k], b.state().vx[k]) << k;
  }
  EXPECT_EQ(a.state().top_vz, b.state().top_vz);

  expect_scene_error({"walls.normal_control=bottom"}, "walls.normal_control");
}

TEST(ShearCell, LammpsDataRoundTripAndStart) {
  ParamReader p = ParamReader::from_file(kTiny);
  const auto sc = read_shear_cell_scene(p, kTiny.parent_path());
  const State s = prepare_packing(sc);
  const fs::path dir = fresh_dir("lammps");
  fs::create_directories(dir);
  io::write_file_atomic(dir / "packing.data", lammps_data_text(s, "test packing"));
  const State t = read_lammps_data(dir / "packing.data");
  ASSERT_EQ(t.size(), s.size());
  EXPECT_EQ(t.n_free, s.n_free);
  EXPECT_EQ(t.n_bottom, s.n_bottom);
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_EQ(t.x[k], s.x[k]);
    EXPECT_EQ(t.z[k], s.z[k]);
    EXPECT_EQ(t.r[k], s.r[k]);
    EXPECT_EQ(t.type[k], s.type[k]);
  }
  // A job started from the file instead of a prepared packing.
  const std::vector<std::string> sets{"init.lammps_data=\"" + (dir / "packing.data").string() + "\"",
                                      "run.steps=500", "run.t_transient=0", "run.sample_every=0.01",
                                      "measure.blocks=2"};
  // dem.N is in the tiny scene: it cannot be combined with a data file.
  DemJobOptions o = tiny(dir / "run", sets);
  o.scene = tiny_variant("lammps_n", "t_average = 30", "");
  EXPECT_THROW(run_dem_job(o), InputError);
  {
    std::string text = slurp(o.scene);
    text.replace(text.find("N = 150"), 7, "");
    io::write_file_atomic(o.scene, text);
  }
  const auto r = run_dem_job(o);
  ASSERT_TRUE(r.completed);
  EXPECT_EQ(r.summary["grains"]["free"].get<std::size_t>(), s.n_free);
  EXPECT_EQ(r.summary["initial_state"], "lammps_data");
}

}  // namespace
}  // namespace nlrheo::dem
