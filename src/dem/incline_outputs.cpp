// The incline's additions to a DEM job's outputs (incline_outputs.hpp).
#include "incline_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"

namespace nlrheo::dem::detail {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The stress ratio is read this far from the base and from the surface [d]: the base's grains
// and the dilute surface add noise, not bias (steady momentum balance makes the ratio tan theta
// at every depth), and a layer of 8 d still keeps a band of 4 d.
constexpr double kRatioMargin = 2.0;

MeanErr block_mean(const std::vector<double>& v) {
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  if (f.empty()) return {kNaN, kNaN};
  double m = 0, q = 0;
  for (double x : f) m += x;
  m /= static_cast<double>(f.size());
  for (double x : f) q += (x - m) * (x - m);
  const double n = static_cast<double>(f.size());
  return {m, n > 1 ? std::sqrt(q / (n - 1) / n) : kNaN};
}

nlohmann::json as_json(const MeanErr& m) { return {{"mean", m.mean}, {"stderr", m.err}}; }

// Packing fraction of the bulk: the mean over the slabs in [h/4, 3h/5] of the nominal thickness.
double bulk_phi(const Profiles& pr, double h) {
  double s = 0;
  int n = 0;
  for (std::size_t k = 0; k < pr.z.size(); ++k)
    if (pr.z[k] >= 0.25 * h && pr.z[k] <= 0.6 * h && std::isfinite(pr.phi[k].mean)) {
      s += pr.phi[k].mean;
      ++n;
    }
  return n > 0 ? s / n : kNaN;
}

// The surface: the highest z where phi falls through half the bulk value (linear between slabs).
double surface_height(const Profiles& pr, double phi_b) {
  double zs = 0;
  for (std::size_t k = 0; k + 1 < pr.z.size(); ++k) {
    const double a = pr.phi[k].mean, b = pr.phi[k + 1].mean;
    if (a >= 0.5 * phi_b && b < 0.5 * phi_b)
      zs = pr.z[k] + (a - 0.5 * phi_b) / (a - b) * (pr.z[k + 1] - pr.z[k]);
  }
  return zs;
}
}  // namespace

ProfileExtras incline_profile_extras(const ProfileAccumulator& acc, const Profiles& pr,
                                     const InclineScene& s) {
  // I = |du_x/dz| d / sqrt(sigma_zz / rho) per block (central differences of the block's u_x),
  // then mean and standard error over the blocks, as every other column.
  const auto u = acc.block_u_x();
  const auto szz = acc.block_stress(false);
  const std::size_t nb = pr.z.size();
  std::vector<double> I(nb, kNaN), I_err(nb, kNaN);
  for (std::size_t k = 1; k + 1 < nb; ++k) {
    std::vector<double> v;
    const double dz = pr.z[k + 1] - pr.z[k - 1];
    for (std::size_t b = 0; b < u.size(); ++b) {
      const double g = (u[b][k + 1] - u[b][k - 1]) / dz;
      v.push_back(szz[b][k] > 0 ? std::fabs(g) / std::sqrt(szz[b][k]) : kNaN);
    }
    const MeanErr m = block_mean(v);
    I[k] = m.mean;
    I_err[k] = m.err;
  }
  ProfileExtras e;
  e.columns = {{"I", I}, {"I_err", I_err}};
  e.description = fmt::format(
      "nlrheo dem {} ({}): time-averaged profiles of a layer down a rough incline, theta = {} deg, "
      "h = {:.4g} d, L_x = {:g} d\n"
      "units: d = rho = g = 1, stress in rho g d, velocity in sqrt(g d); z = slab centre above the base "
      "surface, slab width {} d\n"
      "phi: exact disk area in the slab; u_x: area(mass)-weighted, downslope positive; sigma = kinetic + "
      "contact (contact virial spread along the centre-to-centre branch line), compressive positive; "
      "-sigma_xz / sigma_zz = tan theta in steady state (sigma_xz < 0 under downslope shear)\n"
      "Y = |sigma_xz| / (mu_c sigma_zz), mu_c = {}; I = |du_x/dz| d / sqrt(sigma_zz/rho) per block "
      "(central differences); *_err: standard error from {} block averages of {} samples",
      kVersion, kGitRevision, s.theta, s.h, s.L_x, s.grains.bin, s.grains.mu_c, s.grains.blocks, pr.samples);
  return e;
}

nlohmann::json incline_summary(const InclineScene& s, const ProfileAccumulator& acc, const Profiles& pr,
                               const InclineMonitor& mon, double t_end) {
  nlohmann::json j = mon.summary(t_end, s.stop_time);
  const double phi_b = bulk_phi(pr, s.h);
  const double zs = surface_height(pr, phi_b);
  double area = 0;
  for (const auto& p : pr.phi)
    if (std::isfinite(p.mean)) area += p.mean * s.grains.bin;
  j["theta"] = s.theta;
  j["theta_start"] = s.theta_start;
  j["t_start"] = s.t_start;
  j["h_nominal"] = s.h;
  j["phi_bulk"] = phi_b;
  j["surface_height"] = zs;
  j["mass_thickness"] = area / phi_b;
  j["surface_note"] =
      "surface_height: highest z where phi falls through phi_bulk/2; mass_thickness: grain area per "
      "length / phi_bulk; phi_bulk: mean phi over [h/4, 3h/5] of the nominal h";
  // The bulk stress ratio per block: minus the sum of sigma_xz over that of sigma_zz across the slabs at
  // least kRatioMargin from the base and from the surface; mean and standard error of the blocks.
  const auto sxz = acc.block_stress(true), szz = acc.block_stress(false);
  std::vector<double> ratios;
  for (std::size_t b = 0; b < sxz.size(); ++b) {
    double a = 0, c = 0;
    for (std::size_t k = 0; k < pr.z.size(); ++k)
      if (pr.z[k] >= kRatioMargin && pr.z[k] <= zs - kRatioMargin && std::isfinite(sxz[b][k]) &&
          std::isfinite(szz[b][k])) {
        a += sxz[b][k];
        c += szz[b][k];
      }
    // sigma_xz < 0 under downslope shear (measure.hpp's sign: the faster grains above drag
    // the slower below forward), so the ratio that equals tan theta is -sigma_xz/sigma_zz.
    ratios.push_back(c > 0 ? -a / c : kNaN);
  }
  const MeanErr r = block_mean(ratios);
  j["stress_ratio"] = as_json(r);
  j["stress_ratio"]["tan_theta"] = std::tan(s.theta * kPi / 180.0);
  j["stress_ratio"]["band"] = {kRatioMargin, zs - kRatioMargin};
  j["stress_ratio"]["note"] =
      "-sum sigma_xz / sum sigma_zz over the band [z] per block (downslope shear positive); tan theta in "
      "steady state";
  return j;
}

}  // namespace nlrheo::dem::detail
