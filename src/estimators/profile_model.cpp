#include "nlrheo/estimators/profile_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

int forward_model_grid_points(double length, double max_spacing) {
  int n = static_cast<int>(std::ceil(length / max_spacing * (1 - 1e-12))) + 1;  // 55/0.05: 1101 points
  if (n % 2 == 0) ++n;
  return std::max(n, 5);
}

double hermite(const std::vector<double>& z, const std::vector<double>& u, const std::vector<double>& du,
               double x) {
  const std::size_t n = z.size();
  if (x <= z.front()) return u.front();
  if (x >= z.back()) return u.back();
  std::size_t k = static_cast<std::size_t>(std::upper_bound(z.begin(), z.end(), x) - z.begin()) - 1;
  k = std::min(k, n - 2);
  const double h = z[k + 1] - z[k], t = (x - z[k]) / h, t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * u[k] + (t3 - 2 * t2 + t) * h * du[k] + (-2 * t3 + 3 * t2) * u[k + 1] +
         (t3 - t2) * h * du[k + 1];
}

ProfileModel::ProfileModel(calibration::ProfileData data, ProfileModelOptions options)
    : data_(std::move(data)), options_(options) {
  const auto& p = data_;
  auto fail = [&](const std::string& why) {
    throw InputError(fmt::format("'{}': forward model: {}", p.source, why));
  };
  if (!(p.H > 0) || !(p.Delta >= 0) || !(p.d > 0) || !(p.rho > 0))
    fail("needs H > 0, Delta >= 0, d > 0, rho > 0");
  if (!(p.tau > 0) || !(p.P_b > 0)) fail("needs tau > 0 and P_b > 0");
  if (!(options_.wall_exclusion >= 0))
    fail(fmt::format("wall_exclusion = {}: must be >= 0", options_.wall_exclusion));
  if (!(options_.max_grid_spacing > 0))
    fail(fmt::format("max_grid_spacing = {}: must be > 0", options_.max_grid_spacing));
  if (!(options_.wall_factor > 0)) fail(fmt::format("wall_factor = {}: must be > 0", options_.wall_factor));
  if (p.u.size() != p.z.size()) fail(fmt::format("{} z values but {} velocities", p.z.size(), p.u.size()));
  if (!p.u_err.empty() && p.u_err.size() != p.z.size()) fail("u_err size differs from z");
  if (!p.P.empty() && p.P.size() != p.z.size()) fail("P size differs from z");

  const double L = p.H / 2 + p.Delta;  // data units
  const double z_max = L - options_.wall_exclusion * p.d;
  used_.assign(p.z.size(), 0);
  sigma_.assign(p.z.size(), 1.0);
  for (std::size_t k = 0; k < p.z.size(); ++k) {
    used_[k] = std::fabs(p.z[k]) <= z_max;
    if (!p.u_err.empty()) {
      sigma_[k] = p.u_err[k];
      if (used_[k] && !(sigma_[k] > 0))
        fail(fmt::format("u_err = {} at z = {}: must be > 0", sigma_[k], p.z[k]));
    }
    used_points_ += used_[k];
  }
  if (used_points_ < 2)
    fail(fmt::format("{} bins with |z| <= L - {} d = {}: need at least 2", used_points_,
                     options_.wall_exclusion, z_max));

  if (options_.measured_pressure && !p.P.empty()) {
    // All bins inside the cell (wall slip does not bias P; the P next to the walls is what
    // sets the wall's I), and the wall pressure P_w, when known, at z = +-L beyond the bins.
    std::vector<std::size_t> idx;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (std::fabs(p.z[k]) <= L) idx.push_back(k);
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return p.z[a] < p.z[b]; });
    const bool add_walls = p.P_w > 0 && !idx.empty();
    if (add_walls && p.z[idx.front()] > -L) table_z_.push_back(-L / p.d), table_P_.push_back(p.P_w);
    for (std::size_t k : idx) table_z_.push_back(p.z[k] / p.d), table_P_.push_back(p.P[k]);
    if (add_walls && p.z[idx.back()] < L) table_z_.push_back(L / p.d), table_P_.push_back(p.P_w);
    const std::string broken = check_pressure_table(table_z_, table_P_, L / p.d);
    if (!broken.empty()) fail("measured P(z): " + broken);
  }

  // The data's orientation: the sign of its least-squares slope over the compared bins.
  double zm = 0, um = 0;
  for (std::size_t k = 0; k < p.z.size(); ++k)
    if (used_[k]) zm += p.z[k], um += p.u[k];
  zm /= used_points_, um /= used_points_;
  double slope = 0;
  for (std::size_t k = 0; k < p.z.size(); ++k)
    if (used_[k]) slope += (p.z[k] - zm) * (p.u[k] - um);
  orientation_ = slope < 0 ? -1.0 : 1.0;

  const double Ls = L / p.d;
  n_ = forward_model_grid_points(2 * Ls, options_.max_grid_spacing);
}

ProfileModel::~ProfileModel() = default;
ProfileModel::ProfileModel(ProfileModel&&) noexcept = default;
ProfileModel& ProfileModel::operator=(ProfileModel&&) noexcept = default;

double ProfileModel::spread_squared() const {
  double sw = 0, swu = 0;
  for (std::size_t k = 0; k < data_.u.size(); ++k)
    if (used_[k]) sw += 1 / (sigma_[k] * sigma_[k]), swu += data_.u[k] / (sigma_[k] * sigma_[k]);
  const double mean = swu / sw;
  double sum = 0;
  for (std::size_t k = 0; k < data_.u.size(); ++k)
    if (used_[k]) sum += std::pow((data_.u[k] - mean) / sigma_[k], 2);
  return sum;
}

Scene ProfileModel::scene_for(const Rheology& rheology) const {
  const auto& p = data_;
  Scene s;
  s.rheology = rheology;
  auto& c = s.as<ShearCellParams>();
  c.H = p.H / p.d, c.Delta = p.Delta / p.d, c.P_b = p.P_b;
  c.P_w = p.P_w > 0 ? p.P_w : p.P_b;
  c.pressure_z = table_z_, c.pressure_P = table_P_;
  c.Y_b = p.tau / (critical_friction(rheology.law) * p.P_b);
  s.bottom = s.top = BoundaryCondition{BoundaryType::Local, 0, options_.wall_factor};
  s.n = n_;
  return s;
}

Solution1D ProfileModel::solve(const Rheology& rheology, std::string& why, Scene& scene) {
  Solution1D failed;
  failed.status = FlowStatus::Failed;
  if (!(rheology.nu > 0) || !std::isfinite(rheology.nu)) {
    why = fmt::format("nu = {}: the forward model needs nu > 0", rheology.nu);
    return failed;
  }
  scene = scene_for(rheology);
  const ShearCellParams& cell = scene.as<ShearCellParams>();
  const double L = cell.half_width();
  const double h = 2 * L / (n_ - 1);
  if (h * h / (12 * rheology.nu) > kCompact4Limit) {
    why = fmt::format("nu = {:.6g} too small for the grid (h = {:.4g} d; lower max_grid_spacing)",
                      rheology.nu, h);
    return failed;
  }
  const double mu_c = critical_friction(rheology.law);
  const double tau = cell.Y_b * mu_c * cell.P_b;
  for (double zw : {-L, L}) {
    const double Yw = tau / (mu_c * shear_cell_pressure(cell, zw));
    if (!(Yw > 1)) {
      why = fmt::format(
          "Y = {:.6g} <= 1 at the wall z = {:g}: the local wall condition needs Y > 1 (mu_c = {:.6g})", Yw,
          zw * data_.d, mu_c);
      return failed;
    }
  }
  if (!solver_) solver_ = std::make_unique<Solver1D>(scene);
  else solver_->set_scene(scene);
  Solution1D sol = last_s_.empty() ? solver_->solve() : solver_->solve(last_s_);
  if (sol.status == FlowStatus::Flowing) last_s_ = sol.s;
  else why = fmt::format("{}: {}", to_string(sol.status), sol.message);
  return sol;
}

namespace {
/// Model velocity at the data z (data units, orientation applied, no offset) and the offset.
double compare(const Solution1D& sol, const calibration::ProfileData& p, const std::vector<char>& used,
               const std::vector<double>& sigma, double orientation, std::vector<double>& m) {
  const double scale = orientation / std::sqrt(p.rho);
  m.resize(p.z.size());
  double sw = 0, swd = 0;
  for (std::size_t k = 0; k < p.z.size(); ++k) {
    m[k] = scale * hermite(sol.field.z, sol.u, sol.gamma_dot, p.z[k] / p.d);
    if (used[k]) {
      const double w = 1 / (sigma[k] * sigma[k]);
      sw += w, swd += w * (p.u[k] - m[k]);
    }
  }
  return swd / sw;
}
}  // namespace

bool ProfileModel::residuals(const Rheology& rheology, std::span<double> r, std::string* message) {
  std::string why;
  Scene scene;
  const Solution1D sol = solve(rheology, why, scene);
  if (sol.status != FlowStatus::Flowing) {
    if (message) *message = why;
    std::fill(r.begin(), r.end(), kNaN);
    return false;
  }
  std::vector<double> m;
  const double c = compare(sol, data_, used_, sigma_, orientation_, m);
  std::size_t j = 0;
  for (std::size_t k = 0; k < m.size(); ++k)
    if (used_[k]) r[j++] = (m[k] + c - data_.u[k]) / sigma_[k];
  return true;
}

ProfilePrediction ProfileModel::predict(const Rheology& rheology) {
  ProfilePrediction out;
  const auto& p = data_;
  out.pressure = table_z_.empty() ? "analytic" : "measured";
  out.orientation = orientation_;
  out.weighted = !p.u_err.empty();
  out.points = used_points_;
  out.used = used_;
  out.grid_points = n_;
  out.tau = p.tau;
  out.Y_b = p.tau / (critical_friction(rheology.law) * p.P_b);
  std::string why;
  Scene scene;
  const Solution1D sol = solve(rheology, why, scene);
  out.status = sol.status;
  if (sol.status != FlowStatus::Flowing) {
    out.message = why;
    out.u_at_data.assign(p.z.size(), kNaN);
    out.offset = out.chi2 = kNaN;
    return out;
  }
  out.message = sol.message;
  std::vector<double> m;
  out.offset = compare(sol, p, used_, sigma_, orientation_, m);
  out.u_at_data.resize(m.size());
  for (std::size_t k = 0; k < m.size(); ++k) {
    out.u_at_data[k] = m[k] + out.offset;
    if (used_[k]) {
      const double r = (out.u_at_data[k] - p.u[k]) / sigma_[k];
      out.residuals.push_back(r);
      out.chi2 += r * r;
    }
  }
  const std::size_t n = sol.field.z.size();
  const double scale = orientation_ / std::sqrt(p.rho);
  out.z.resize(n), out.u.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    out.z[i] = sol.field.z[i] * p.d, out.u[i] = scale * sol.u[i] + out.offset;
  out.I = sol.I, out.P = sol.field.P, out.Y = sol.field.Y, out.s = sol.s;
  return out;
}

ProfilePrediction predict_profile(const Rheology& rheology, const calibration::ProfileData& data,
                                  const ProfileModelOptions& options) {
  return ProfileModel(data, options).predict(rheology);
}

}  // namespace nlrheo
