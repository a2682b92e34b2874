// Longer DEM runs (label `slow`, not in the default test run): a wider cell without buffers
// (linear profile, stress transmitted) and the buffer forcing's pressure rise.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "nlrheo/dem/job.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem {
namespace {

namespace fs = std::filesystem;
const fs::path kTiny = fs::path(NLRHEO_SOURCE_DIR) / "data/scenes/dem_tiny.toml";

std::vector<double> col(const io::CsvTable& t, const std::string& n) {
  for (std::size_t k = 0; k < t.names.size(); ++k)
    if (t.names[k] == n) return t.columns[k];
  return {};
}

DemJobResult run(const std::string& name, std::vector<std::string> sets) {
  DemJobOptions o;
  o.scene = kTiny;
  o.output = fs::temp_directory_path() / ("nlrheo_slow_dem_" + name);
  fs::remove_all(o.output);
  o.overrides = std::move(sets);
  o.progress = false;
  o.plot = false;
  o.threads = 1;
  return run_dem_job(o);
}

TEST(DemSlow, WiderCellWithoutBuffersIsLinearAndCarriesPw) {
  const auto r =
      run("wide", {"dem.N=700", "cell.H=20", "cell.Delta=3", "run.t_transient=60", "run.t_average=150"});
  ASSERT_TRUE(r.completed);
  EXPECT_NEAR(r.summary["walls"]["normal_stress_top_every_step"].get<double>(), 1.0, 0.02);
  const auto t = io::read_csv(fs::temp_directory_path() / "nlrheo_slow_dem_wide/profiles.csv");
  const auto z = col(t, "z"), u = col(t, "u_x"), ue = col(t, "u_x_err"), szz = col(t, "sigma_zz");
  double S = 0, Sz = 0, Szz = 0, Su = 0, Szu = 0, p = 0;
  int n = 0;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) < 10 && ue[k] > 0) {
      const double w = 1 / (ue[k] * ue[k]);
      S += w;
      Sz += w * z[k];
      Szz += w * z[k] * z[k];
      Su += w * u[k];
      Szu += w * z[k] * u[k];
      p += szz[k];
      ++n;
    }
  const double D = S * Szz - Sz * Sz, b = (S * Szu - Sz * Su) / D, a = (Szz * Su - Sz * Szu) / D;
  double chi2 = 0;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) < 10 && ue[k] > 0) chi2 += std::pow((u[k] - a - b * z[k]) / ue[k], 2);
  std::printf("wide: <sigma_zz> %.4f, slope %.4f, reduced chi2 %.2f\n", p / n, b, chi2 / (n - 2));
  EXPECT_NEAR(p / n, 1.0, 0.02);
  EXPECT_LT(chi2 / (n - 2), 3.0);
}

TEST(DemSlow, BufferForcingRaisesBulkPressure) {
  // One buffer adds P_b - P_w = integral of the force density = phi rho g sqrt(2 pi) d
  // (docs/physics.md#pressure-profile) when its Gaussian lies inside the cell; Delta = 5 keeps it there.
  const double g = 0.4;
  const auto r = run("buffer", {"dem.N=700", "cell.H=16", "cell.Delta=5", "buffer.g=0.4",
                                "run.t_transient=60", "run.t_average=100"});
  ASSERT_TRUE(r.completed);
  const auto t = io::read_csv(fs::temp_directory_path() / "nlrheo_slow_dem_buffer/profiles.csv");
  const auto z = col(t, "z"), szz = col(t, "sigma_zz"), phi = col(t, "phi");
  double pb = 0, ph = 0;
  int n = 0;
  for (std::size_t k = 0; k < z.size(); ++k)
    if (std::fabs(z[k]) < 3) {
      pb += szz[k];
      ph += phi[k];
      ++n;
    }
  pb /= n;
  ph /= n;
  const double expected = 1.0 + ph * g * std::sqrt(2 * M_PI);
  std::printf("buffer: P_b %.4f, expected %.4f (phi %.3f)\n", pb, expected, ph);
  // phi varies across the buffer (the estimate uses the bulk value): 5 %.
  EXPECT_NEAR(pb / expected, 1.0, 0.05);
}

}  // namespace
}  // namespace nlrheo::dem
