// The 2D solver (issue 5): agreement with the 1D solver, manufactured solutions (observed order 2
// in each direction, exact recovery of a discrete solution), the analytic Jacobian, boundary
// conditions (periodic, mixed, a step in Y), the outputs of `nlrheo solve` (app::solve2d_into) and scene validation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <fmt/format.h>

#include "nlrheo/app/outputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/discretization2d.hpp"
#include "nlrheo/solvers/solve1d.hpp"
#include "nlrheo/solvers/solve2d.hpp"
#include "scene2d_helpers.hpp"

namespace nlrheo {
namespace {

using test2d::all_finite;
using test2d::kFrictional;
using test2d::scene_from;
using test2d::solve_flowing;

// Newton on both sides reaches max|R| ~ 1e-13; the discrete solutions then agree to ~1e-11.
constexpr double kAgreementWith1D = 1e-8;
// Observed order from three nested grids; the asymptotic regime is reached within ~0.1 here.
constexpr double kOrderTolerance = 0.15;

// ---- 1D agreement ---------------------------------------------------------------------------
// The paper's shear cell as a field2d scene: the 1D stress field written to a CSV grid that does
// not depend on x (bilinear interpolation reproduces it exactly at the nodes), neumann sides.
TEST(Solver2D, XIndependentFieldReproduces1D) {
  const int n = 201;
  const auto [scene1, sol1] = test2d::solve1d_from(fmt::format(
      "{}[cell]\nH=45\nDelta=5\nY_b=0.9\nP_w=0.6\n[grid]\nn={}\n[solver]\nscheme='second_order'\n",
      kFrictional, n));
  ASSERT_EQ(sol1.status, FlowStatus::Flowing) << sol1.message;

  const auto dir = std::filesystem::temp_directory_path() / fmt::format("nlrheo-2d-{}", ::getpid());
  std::filesystem::create_directories(dir);
  io::CsvTable t;
  std::vector<double> xs, zs, mu, P;
  const double L = scene1.as<ShearCellParams>().half_width();
  for (double x : {0.0, 10.0})
    for (int j = 0; j < n; ++j) {
      xs.push_back(x), zs.push_back(sol1.field.z[j] + L);
      mu.push_back(sol1.field.mu_a[j]), P.push_back(sol1.field.P[j]);
    }
  t.add("x", xs), t.add("z", zs), t.add("mu_a", mu), t.add("P", P);
  io::write_file_atomic(dir / "cell.csv", t.to_text());

  const Scene2D scene2 =
      scene_from(fmt::format("{}[field2d]\nL_x=10\nL_z={}\nfile='{}'\n[boundary.left]\ntype='neumann'\n["
                             "boundary.right]\ntype='neumann'\n"
                             "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='local'\n[grid]\nn_x="
                             "5\nn_z={}\n[solver]\ntolerance=1e-13\n",
                             kFrictional, 2 * L, (dir / "cell.csv").string(), n));
  const Solution2D sol2 = solve_scene2d(scene2);
  ASSERT_EQ(sol2.status, Status2D::Flowing) << sol2.message;
  double e = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < 5; ++i)
      e = std::max(e, std::fabs(sol2.I[scene2.field.index(i, j)] - sol1.I[j]) / sol1.I[j]);
  EXPECT_LT(e, kAgreementWith1D);
  std::printf("[ measured ] max |I_2D - I_1D| / I_1D = %.2e (n_z = %d)\n", e, n);
  std::filesystem::remove_all(dir);
}

// ---- manufactured solutions -----------------------------------------------------------------
// I_m = I_0 exp(A sin(pi x/L_x) cos(pi z/L_z) + B x z/(L_x L_z)) and
// mu_a = mu(I_m)(1 - nu (Laplacian(s_m) + |grad s_m|^2)), s_m = ln I_m: I_m solves the law exactly.
std::string manufactured_scene(int n_x, int n_z) {
  const std::string s = "(log(0.02) + 0.8*sin(pi*x/L_x)*cos(pi*z/L_z) + 0.5*x*z/(L_x*L_z))";
  const std::string sx = "(0.8*pi/L_x*cos(pi*x/L_x)*cos(pi*z/L_z) + 0.5*z/(L_x*L_z))";
  const std::string sz = "(-0.8*pi/L_z*sin(pi*x/L_x)*sin(pi*z/L_z) + 0.5*x/(L_x*L_z))";
  const std::string lap = "(-0.8*(pi^2/L_x^2 + pi^2/L_z^2)*sin(pi*x/L_x)*cos(pi*z/L_z))";
  const std::string mu =
      fmt::format("((0.267 + 1.148*exp({})) * (1 - 8.08*({} + {}^2 + {}^2)))", s, lap, sx, sz);
  std::string toml = std::string(kFrictional) + "[field2d]\nL_x=20\nL_z=16\nmu_a='" + mu + "'\n";
  for (const char* side : {"left", "right", "bottom", "top"})
    toml += fmt::format("[boundary.{}]\ntype='dirichlet'\nI='exp({})'\n", side, s);
  return toml + fmt::format("[grid]\nn_x={}\nn_z={}\n[solver]\ntolerance=1e-13\n", n_x, n_z);
}

double exact_error(const Scene2D& sc, const Solution2D& sol) {
  const auto& f = sc.field;
  double e = 0;
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const double x = f.x[i], z = f.z[j];
      const double I =
          0.02 * std::exp(0.8 * std::sin(M_PI * x / 20) * std::cos(M_PI * z / 16) + 0.5 * x * z / 320);
      e = std::max(e, std::fabs(sol.I[f.index(i, j)] - I) / I);
    }
  return e;
}

struct Refinement {
  const char* name;
  int fx, fz;  // refinement factor per level in x and z
};
class ManufacturedOrder : public ::testing::TestWithParam<Refinement> {};

TEST_P(ManufacturedOrder, ObservedOrderTwo) {
  // Refining one direction with the other fixed at a fine grid: the fixed direction's error is
  // the same at shared nodes, so differences of successive solutions isolate the refined one.
  const Refinement r = GetParam();
  const int base_x = r.fx > 1 ? 17 : 129, base_z = r.fz > 1 ? 17 : 129;
  std::vector<Scene2D> scenes;
  std::vector<Solution2D> sols;
  scenes.reserve(3);
  for (int level = 0; level < 3; ++level) {
    const int nx = (base_x - 1) * (r.fx > 1 ? 1 << level : 1) + 1,
              nz = (base_z - 1) * (r.fz > 1 ? 1 << level : 1) + 1;
    scenes.push_back(scene_from(manufactured_scene(nx, nz)));
  }
  for (auto& sc : scenes) {
    sols.push_back(solve_scene2d(sc));
    ASSERT_EQ(sols.back().status, Status2D::Flowing) << sols.back().message;
  }
  auto diff = [&](int c) {
    const auto &a = scenes[c].field, &b = scenes[c + 1].field;
    const int sx = (b.n_x - 1) / (a.n_x - 1), sz = (b.n_z - 1) / (a.n_z - 1);
    double e = 0;
    for (int j = 0; j < a.n_z; ++j)
      for (int i = 0; i < a.n_x; ++i) {
        const double u = sols[c].I[a.index(i, j)], v = sols[c + 1].I[b.index(sx * i, sz * j)];
        e = std::max(e, std::fabs(u - v) / u);
      }
    return e;
  };
  const double p = std::log2(diff(0) / diff(1));
  std::printf("[ measured ] refining %s: observed order %.3f\n", r.name, p);
  EXPECT_NEAR(p, 2.0, kOrderTolerance) << r.name << ": differences " << diff(0) << ", " << diff(1);
  if (r.fx > 1 && r.fz > 1) {
    const double pe = std::log2(exact_error(scenes[1], sols[1]) / exact_error(scenes[2], sols[2]));
    std::printf("[ measured ] error against I_m: order %.3f\n", pe);
    EXPECT_NEAR(pe, 2.0, kOrderTolerance) << "error against I_m: " << exact_error(scenes[1], sols[1]) << ", "
                                          << exact_error(scenes[2], sols[2]);
  }
}

INSTANTIATE_TEST_SUITE_P(Directions, ManufacturedOrder,
                         ::testing::Values(Refinement{"x", 2, 1}, Refinement{"z", 1, 2},
                                           Refinement{"both", 2, 2}),
                         [](const auto& info) { return std::string(info.param.name); });

// The discrete version of the trick: mu_a from the *discrete* Laplacian of a chosen I_m makes
// I_m the exact discrete solution; Newton must return it to round-off, with every kind of side.
TEST(Solver2D, RecoversDiscreteManufacturedSolution) {
  Scene2D sc =
      scene_from(std::string(kFrictional) +
                 "[field2d]\nL_x=30\nL_z=12\nmu_a=0.3\n[boundary.left]\ntype='periodic'\n[boundary.right]\n"
                 "type='periodic'\n[boundary.bottom]\ntype='neumann'\n[boundary.top]\ntype='dirichlet'\nI=1\n"
                 "[grid]\nn_x=48\nn_z=25\n[solver]\ntolerance=1e-14\n");
  auto& f = sc.field;
  std::vector<double> s(f.size());
  // Periodic in x, even in z about z = 0 (so the neumann mirror holds exactly).
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i)
      s[f.index(i, j)] = std::log(0.01) +
                         0.6 * std::sin(2 * M_PI * f.x[i] / f.L_x) * std::cos(M_PI * f.z[j] / (2 * f.L_z)) -
                         1.0 * (f.z[j] / f.L_z) * (f.z[j] / f.L_z);
  const PowerLaw law{0.267, 1.148, 1.0};
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      auto at = [&](int ii, int jj) {
        ii = (ii + f.n_x) % f.n_x;
        if (jj < 0) jj = -jj;
        return s[f.index(ii, jj)];
      };
      const std::size_t k = f.index(i, j);
      const double s0 = s[k];
      const double lap =
          (std::exp(at(i + 1, j) - s0) + std::exp(at(i - 1, j) - s0) - 2) / (f.h_x * f.h_x) +
          (j + 1 < f.n_z ? (std::exp(at(i, j + 1) - s0) + std::exp(at(i, j - 1) - s0) - 2) / (f.h_z * f.h_z)
                         : 0);
      f.mu_a[k] = law.mu(std::exp(s0)) * (1 - 8.08 * lap);
      f.Y[k] = f.mu_a[k] / 0.267;
      ASSERT_GT(f.mu_a[k], 0);
      if (j + 1 == f.n_z) f.s_fixed[k] = s0;
    }
  const Solution2D sol = solve_scene2d(sc);
  ASSERT_EQ(sol.status, Status2D::Flowing) << sol.message;
  double e = 0;
  for (std::size_t k = 0; k < s.size(); ++k) e = std::max(e, std::fabs(sol.s[k] - s[k]));
  std::printf("[ measured ] discrete manufactured: max |s - s_m| = %.2e\n", e);
  EXPECT_LT(e, 1e-10) << "max |s - s_m|";
}

// ---- the Jacobian ---------------------------------------------------------------------------
class Collect final : public JacobianSink {
 public:
  std::map<std::pair<std::size_t, std::size_t>, double> entries;
  const StressField2D* f = nullptr;
  void row(const JacobianRow& r) override {
    for (int k = 0; k < r.count; ++k) {
      const int ci = (r.col_i[k] + f->n_x) % f->n_x, cj = (r.col_j[k] + f->n_z) % f->n_z;
      entries[{f->index(r.i, r.j), f->index(ci, cj)}] += r.value[k];
    }
  }
};

TEST(Solver2D, JacobianMatchesCentralDifferences) {
  for (const char* rheology : {test2d::kFrictional, test2d::kFrictionless}) {
    const Scene2D sc =
        scene_from(std::string(rheology) +
                   "[field2d]\nL_x=9\nL_z=7\nmu_a='mu_c*(1 + 0.4*sin(x)*cos(z))'\n"
                   "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
                   "[boundary.bottom]\ntype='neumann'\n[boundary.top]\ntype='dirichlet'\nI=0.1\n"
                   "[grid]\nn_x=7\nn_z=6\n");
    const auto& f = sc.field;
    const auto disc = make_discretization2d(sc.rheology, f);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> U(-7, -2);
    std::vector<double> s(f.size());
    for (auto& v : s) v = U(rng);
    Patch2D p;
    auto g = ghosted_serial(f, s.data(), p);
    Collect J;
    J.f = &f;
    disc->jacobian(g.data(), p, J);
    std::vector<double> Rp(f.size()), Rm(f.size());
    double worst = 0;
    for (std::size_t c = 0; c < f.size(); ++c) {
      const double h = 1e-6;
      auto sp = s, sm = s;
      sp[c] += h, sm[c] -= h;
      auto gp = ghosted_serial(f, sp.data(), p), gm = ghosted_serial(f, sm.data(), p);
      disc->residual(gp.data(), p, Rp.data());
      disc->residual(gm.data(), p, Rm.data());
      for (std::size_t r = 0; r < f.size(); ++r) {
        const double fd = (Rp[r] - Rm[r]) / (2 * h);
        const auto it = J.entries.find({r, c});
        const double an = it == J.entries.end() ? 0.0 : it->second;
        worst = std::max(worst, std::fabs(fd - an) / (1 + std::fabs(an)));
      }
    }
    EXPECT_LT(worst, 1e-7);  // central differences: O(h^2) truncation + O(eps/h) round-off
  }
}

// ---- boundary conditions and rough fields ---------------------------------------------------
TEST(Solver2D, StepInYWithPeriodicSidesConverges) {
  const Scene2D sc = scene_from(test2d::step_scene(129, 65));
  Solution2D sol;
  ASSERT_NO_FATAL_FAILURE(solve_flowing(sc, sol));
  const auto& f = sc.field;
  // Far from the bottom the flowing strip (Y = 1.3) is near I_loc = 0.3 mu_c/b and the creeping
  // strip (Y = 0.7) well below it, with I decaying away from the interfaces.
  const int j = f.n_z - 1;
  const double I_flow = sol.I[f.index(f.n_x / 2, j)], I_creep = sol.I[f.index(0, j)];
  const double I_loc = 0.3 * 0.267 / 1.148;
  EXPECT_GT(I_flow, 0.5 * I_loc);
  EXPECT_LT(I_flow, 1.5 * I_loc);
  EXPECT_LT(I_creep, 0.5 * I_flow);
  EXPECT_GT(I_creep, 0);
}

TEST(Solver2D, MixedBoundaryConditionsConverge) {
  // Dirichlet expression left, local bottom, neumann right and top, frictionless (alpha = 1/2).
  const Scene2D sc =
      scene_from(std::string(test2d::kFrictionless) +
                 "[field2d]\nL_x=30\nL_z=20\ntau='0.13*(1 + 0.2*z/L_z)'\nP='1 + 0.3*x/L_x'\n"
                 "[boundary.left]\ntype='dirichlet'\nI='1e-3*(1 + z)'\n[boundary.right]\ntype='neumann'\n"
                 "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='neumann'\n[grid]\nn_x=61\nn_z=41\n");
  Solution2D sol;
  ASSERT_NO_FATAL_FAILURE(solve_flowing(sc, sol));
  EXPECT_LT(sol.newton.residual_norm, sc.solver.tolerance);
}

TEST(Solver2D, PseudoTimeFallbackBringsAPoorGuessHome) {
  // Forced pseudo-time march (CVODE, SPGMR + GAMG) then Newton: the same solution as Newton alone.
  const Scene2D a = scene_from(test2d::step_scene(65, 33));
  const Scene2D b = scene_from(test2d::step_scene(65, 33, "[solver]\npseudo_time='always'\n"));
  const Solution2D sa = solve_scene2d(a), sb = solve_scene2d(b);
  ASSERT_EQ(sa.status, Status2D::Flowing) << sa.message;
  ASSERT_EQ(sb.status, Status2D::Flowing) << sb.message;
  EXPECT_TRUE(sb.used_pseudo_time);
  EXPECT_TRUE(sb.pseudo_time.reached) << sb.pseudo_time.message;
  EXPECT_LT(test2d::max_relative_difference(sb.I, sa.I), 1e-8);
}

TEST(Solver2D, PreconditionersAgree) {
  const Scene2D ref = scene_from(test2d::step_scene(65, 65, "[solver]\npreconditioner='lu'\n"));
  const Solution2D sr = solve_scene2d(ref);
  ASSERT_EQ(sr.status, Status2D::Flowing) << sr.message;
  for (const char* pc : {"auto", "gamg", "mg", "hypre", "ilu"}) {
    const Scene2D sc =
        scene_from(test2d::step_scene(65, 65, fmt::format("[solver]\npreconditioner='{}'\n", pc)));
    const Solution2D s = solve_scene2d(sc);
    ASSERT_EQ(s.status, Status2D::Flowing) << pc << ": " << s.message;
    EXPECT_LT(test2d::max_relative_difference(s.I, sr.I), 1e-8) << pc;
  }
}

TEST(Solver2D, LocalRheologyAndJopLaw) {
  // nu = 0: I = I_loc(mu_a) node by node, no PDE. Jop law with nu > 0: converges, finite.
  const Scene2D local = scene_from(
      "[rheology]\nlaw='power'\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=0\n"
      "[field2d]\nL_x=10\nL_z=10\nmu_a='mu_c*(0.8 + 0.05*x)'\n[grid]\nn_x=11\nn_z=4\n");
  const Solution2D sl = solve_scene2d(local);
  ASSERT_EQ(sl.status, Status2D::Flowing) << sl.message;
  for (std::size_t k = 0; k < sl.I.size(); ++k)
    EXPECT_DOUBLE_EQ(sl.I[k], std::max(0.0, (local.field.mu_a[k] - 0.267) / 1.148));
  const Scene2D jop = scene_from(
      "[rheology]\nlaw='jop'\nmu_s=0.38\nmu_2=0.64\nI_0=0.28\nnu=5\n"
      "[field2d]\nL_x=20\nL_z=20\nmu_a='0.38*(1.2 - 0.3*z/L_z + 0.1*sin(2*pi*x/L_x))'\n"
      "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
      "[boundary.bottom]\ntype='local'\n[grid]\nn_x=32\nn_z=33\n");
  Solution2D sj;
  ASSERT_NO_FATAL_FAILURE(solve_flowing(jop, sj));
}

TEST(Solver2D, StaticWhenNothingDrivesTheFlow) {
  const Scene2D sc = scene_from(std::string(kFrictional) +
                                "[field2d]\nL_x=10\nL_z=10\nmu_a='0.9*mu_c'\n[grid]\nn_x=5\nn_z=5\n");
  const Solution2D sol = solve_scene2d(sc);
  EXPECT_EQ(sol.status, Status2D::Static) << sol.message;
}

TEST(Solver2D, AntiplaneVelocityOfALayeredFieldIsTheIntegral) {
  // Shear across z everywhere (direction pi/2): u_y(z) = integral of gamma_dot dz, mismatch ~ 0.
  const Scene2D sc =
      scene_from(std::string(kFrictional) +
                 "[field2d]\nL_x=10\nL_z=30\nmu_a='mu_c*(1.2 - 0.4*z/L_z)'\nvelocity='antiplane'\n"
                 "[boundary.left]\ntype='periodic'\n[boundary.right]\ntype='periodic'\n"
                 "[boundary.bottom]\ntype='local'\n[boundary.top]\ntype='neumann'\n[grid]\nn_x=8\nn_z=121\n");
  const Solution2D sol = solve_scene2d(sc);
  ASSERT_EQ(sol.status, Status2D::Flowing) << sol.message;
  ASSERT_EQ(sol.u.size(), sc.field.size());
  EXPECT_LT(sol.velocity_mismatch, 1e-8);
  const auto& f = sc.field;
  // Trapezoidal integral along z at x = 0, shifted to zero mean, against u.
  std::vector<double> u(f.n_z, 0.0);
  for (int j = 1; j < f.n_z; ++j)
    u[j] = u[j - 1] + 0.5 * f.h_z * (sol.gamma_dot[f.index(0, j - 1)] + sol.gamma_dot[f.index(0, j)]);
  double mean = 0;
  for (double v : u) mean += v / f.n_z;
  for (int j = 0; j < f.n_z; ++j)
    EXPECT_NEAR(sol.u[f.index(3, j)], u[j] - mean, 1e-8 * (1 + std::fabs(u.back())));
}

// ---- outputs through the CLI entry point --------------------------------------------------
TEST(Solver2D, Solve2DIntoWritesAllOutputs) {
  const auto out = std::filesystem::temp_directory_path() / fmt::format("nlrheo-2d-out-{}", ::getpid());
  std::filesystem::remove_all(out);
  ParamReader p =
      ParamReader::from_string("[scene]\ngeometry='field2d'\n" + test2d::step_scene(33, 17), "<test>");
  (void)p.get_string("scene.geometry");  // the dispatcher reads [scene]
  std::vector<std::string> warnings;
  (void)app::solve2d_into(p, out, /*plot=*/true, warnings);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  for (const char* name : {"field.vtr", "field.csv", "summary.json", "field.png"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out / name)) << name;
  std::ifstream vtr(out / "field.vtr");
  std::string head((std::istreambuf_iterator<char>(vtr)), {});
  for (const char* name : {"\"I\"", "\"gamma_dot\"", "\"Y\"", "\"P\""})
    EXPECT_NE(head.find(name), std::string::npos) << name;
  const io::CsvTable t = io::read_csv(out / "field.csv");
  EXPECT_EQ(t.columns.front().size(), 33u * 17u);
  std::ifstream js(out / "summary.json");
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j["status"], "flowing");
  EXPECT_EQ(j["scene"]["field2d"]["L_x"], 40);
  std::filesystem::remove_all(out);
}

TEST(Solver2D, FailureWritesFailedSummaryAndThrows) {
  const auto out = std::filesystem::temp_directory_path() / fmt::format("nlrheo-2d-fail-{}", ::getpid());
  std::filesystem::create_directories(out);
  io::write_file_atomic(out / "field.csv", "stale");
  ParamReader p = ParamReader::from_string(
      test2d::step_scene(33, 17, "[solver]\nmax_iterations=1\npseudo_time='never'\n"), "<test>");
  std::vector<std::string> warnings;
  EXPECT_THROW(app::solve2d_into(p, out, false, warnings), SolverError);
  EXPECT_FALSE(std::filesystem::exists(out / "field.csv"));
  std::ifstream js(out / "summary.json");
  EXPECT_EQ(nlohmann::json::parse(js)["status"], "failed");
  std::filesystem::remove_all(out);
}

TEST(Solver2D, ShippedExampleScenesSolve) {
  // data/scenes/field2d_*.toml at a coarser grid: they parse, converge and give a velocity.
  for (const char* name : {"field2d_modulated_cell", "field2d_shear_band"}) {
    ParamReader p = ParamReader::from_file(std::string(NLRHEO_SOURCE_DIR) + "/data/scenes/" + name + ".toml");
    p.apply_override("grid.n_x=56");
    p.apply_override("grid.n_z=41");
    ASSERT_EQ(p.get_string("scene.geometry"), "field2d");
    const Scene2D sc = read_scene2d(p);
    p.finish();
    SCOPED_TRACE(name);
    Solution2D sol;
    ASSERT_NO_FATAL_FAILURE(solve_flowing(sc, sol));
    ASSERT_EQ(sol.u.size(), sc.field.size()) << name;
    // These fields vary along the shear direction's normal, so gamma_dot e_theta is not exactly a
    // gradient: the least-squares u_y is a best fit whose mismatch is reported (here ~0.06-0.1).
    EXPECT_LT(sol.velocity_mismatch, 0.25) << name;
    std::printf("[ measured ] %s: velocity gradient mismatch %.3f\n", name, sol.velocity_mismatch);
    double ymin = 1e300, ymax = 0;
    for (double y : sc.field.Y) ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    EXPECT_LT(ymin, 1) << name << ": a creeping region";
    EXPECT_GT(ymax, 1) << name << ": a flowing region";
  }
}

// ---- validation -----------------------------------------------------------------------------
void expect_input_error(const std::string& toml, const std::string& fragment) {
  try {
    ParamReader p = ParamReader::from_string(toml, "<test>");
    (void)read_scene2d(p);
    p.finish();
    ADD_FAILURE() << "no InputError; expected one mentioning " << fragment;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Scene2D, RejectsBadScenes) {
  const std::string base = std::string(kFrictional) + "[field2d]\nL_x=10\nL_z=10\n";
  const std::string grid = "[grid]\nn_x=5\nn_z=5\n";
  expect_input_error(base + "mu_a='mu_c*(1.1'\n" + grid, "field2d.mu_a");
  expect_input_error(base + "mu_a='mu_c*q'\n" + grid, "field2d.mu_a");
  expect_input_error(base + "mu_a=0.3\ntau=0.3\nP=1\n" + grid, "exactly one of");
  expect_input_error(base + "tau=0.3\n" + grid, "field2d.P");
  expect_input_error(base + "mu_a=0.3\n[boundary.left]\ntype='periodic'\n" + grid, "boundary.right.type");
  expect_input_error(base + "mu_a=0.2\n[boundary.top]\ntype='local'\n" + grid, "boundary.top.type");
  expect_input_error(base + "mu_a=0.3\n[boundary.top]\ntype='dirichlet'\nI='x - 5'\n" + grid,
                     "boundary.top.I");
  expect_input_error(base + "mu_a='-0.1'\n" + grid, "field2d.mu_a");
  expect_input_error(base + "mu_a=0.3\n[grid]\nn_x=2\nn_z=5\n", "grid.n_x");
  expect_input_error(base + "mu_a=0.3\nL_y=3\n" + grid, "unknown key 'field2d.L_y'");
  expect_input_error(base + "file='/nonexistent.csv'\n" + grid, "cannot open");
}

}  // namespace
}  // namespace nlrheo
