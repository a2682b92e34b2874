// One profile's bulk_creep residual; see include/nlrheo/estimators/bulk_creep_model.hpp.
#include "nlrheo/estimators/bulk_creep_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/estimators/bulk_creep_fit.hpp"
#include "nlrheo/estimators/bulk_law.hpp"
#include "nlrheo/estimators/profile_model.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Start value of an edge rate whose window shows no flow: this fraction of the fastest window's
// rate (or kFloorI when no window flows at all).
constexpr double kFloorFraction = 1e-3;
constexpr double kFloorI = 1e-12;
// Smallest sigma of an unweighted (relative) residual: a window with no flow at all.
constexpr double kTiny = 1e-300;
}  // namespace

struct BulkCreepModel::Impl {
  calibration::ProfileData p;
  double z_e = 0;
  calibration::RateWindows w;
  const BulkLaw* model = nullptr;
  std::vector<double> sigma;
  bool weighted = false;
  int n = 0;
  std::vector<double> table_z, table_P;
  std::unique_ptr<Solver1D> solver;
  std::vector<double> last_s;

  /// gamma_dot through the data's windows (data orientation), or empty when the solve fails.
  std::vector<double> window_rates(const PowerLaw& law, double a, double I_lo, double I_hi,
                                   std::string& why) {
    const double L = z_e / p.d;
    Scene s;
    auto& cell = s.as<ShearCellParams>();
    cell.H = 2 * L, cell.Delta = 0, cell.P_b = p.P_b;
    cell.pressure_z = table_z, cell.pressure_P = table_P;
    cell.Y_b = p.tau / (law.mu_c * p.P_b);
    s.n = n;
    if (std::string broken = model->set_up(s, law, a, I_lo, I_hi); !broken.empty()) {
      why = std::move(broken);
      return {};
    }
    if (!solver) solver = std::make_unique<Solver1D>(s);
    else solver->set_scene(s);
    const Solution1D sol = last_s.empty() ? solver->solve() : solver->solve(last_s);
    if (sol.status != FlowStatus::Flowing) {
      why = fmt::format("{}: {}", to_string(sol.status), sol.message);
      return {};
    }
    last_s = sol.s;
    std::vector<double> u(p.z.size(), 0.0);
    const double scale = w.orientation / std::sqrt(p.rho);
    for (const auto& bins : w.bins)
      for (std::size_t k : bins) u[k] = scale * hermite(sol.field.z, sol.u, sol.gamma_dot, p.z[k] / p.d);
    return w.slope_of(u);
  }
};

BulkCreepModel::BulkCreepModel(const calibration::ProfileData& p, const BulkCreepOptions& o,
                               const BulkLaw& model)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.p = p;
  m.model = &model;
  m.z_e = 0.5 * p.H - o.margin * p.d;  // margin and window are in grain diameters
  const double spacing = calibration::min_bin_spacing(p.z);
  const int per_window = std::max(2, static_cast<int>(std::lround(o.window * p.d / spacing)));
  m.w = calibration::rate_windows(m.p, -m.z_e, m.z_e, per_window);
  m.n = forward_model_grid_points(2 * m.z_e / p.d, o.max_grid_spacing);
  const double L = m.z_e / p.d;
  if (o.measured_pressure && !p.P.empty()) {
    std::vector<std::size_t> idx;
    for (std::size_t k = 0; k < p.z.size(); ++k)
      if (std::fabs(p.z[k]) <= m.z_e) idx.push_back(k);
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return p.z[a] < p.z[b]; });
    for (std::size_t k : idx) m.table_z.push_back(p.z[k] / p.d), m.table_P.push_back(p.P[k]);
  } else {
    // The analytic buffer profile of the whole cell, sampled across the bulk.
    ShearCellParams c;
    c.H = p.H / p.d, c.Delta = p.Delta / p.d, c.P_b = p.P_b, c.P_w = p.P_w > 0 ? p.P_w : p.P_b;
    for (int i = 0; i < m.n; ++i) {
      const double z = -L + 2 * L * i / (m.n - 1);
      m.table_z.push_back(z), m.table_P.push_back(shear_cell_pressure(c, z));
    }
  }
  if (const std::string broken = check_pressure_table(m.table_z, m.table_P, L); !broken.empty())
    throw InputError(fmt::format("'{}': bulk_creep: measured P(z): {}", p.source, broken));
  // Without errors the residuals are relative (sigma = |rate|): every window counts alike, as in
  // a fit of ln I, so the slow centre is not drowned by the fast edges.
  m.weighted = m.w.error_kind != "none";
  m.sigma.assign(m.w.size(), 1.0);
  for (std::size_t i = 0; i < m.w.size(); ++i) {
    if (!m.weighted) {
      m.sigma[i] = std::max(std::fabs(m.w.gamma_dot[i]), kTiny);
      continue;
    }
    m.sigma[i] = m.w.gamma_dot_err[i];
    if (!(m.sigma[i] > 0) || !std::isfinite(m.sigma[i]))
      throw InputError(fmt::format("window at z = {:.3g}: rate error {}: must be > 0", m.w.z[i], m.sigma[i]));
  }
}

BulkCreepModel::~BulkCreepModel() = default;
BulkCreepModel::BulkCreepModel(BulkCreepModel&&) noexcept = default;
BulkCreepModel& BulkCreepModel::operator=(BulkCreepModel&&) noexcept = default;

const calibration::ProfileData& BulkCreepModel::profile() const { return impl_->p; }
const calibration::RateWindows& BulkCreepModel::data() const { return impl_->w; }
const std::vector<double>& BulkCreepModel::sigma() const { return impl_->sigma; }
bool BulkCreepModel::weighted() const { return impl_->weighted; }
double BulkCreepModel::mu_b() const { return impl_->p.tau / impl_->p.P_b; }
double BulkCreepModel::z_edge() const { return impl_->z_e; }
std::size_t BulkCreepModel::size() const { return impl_->w.size(); }

Eigen::VectorXd BulkCreepModel::start(double a, bool above_yield) const {
  const Impl& m = *impl_;
  const auto& w = m.w;
  const double scale = std::sqrt(m.p.P_b / m.p.rho) / m.p.d;  // I -> gamma_dot in data units at P_b
  // Start values from the measured rates; one at or below zero (noise) starts from a floor
  // well below the fastest window's.
  double fastest = 0;
  for (std::size_t i = 0; i < w.size(); ++i)
    fastest = std::max(fastest, w.orientation * w.gamma_dot[i] / scale);
  const double floor = fastest > 0 ? kFloorFraction * fastest : kFloorI;
  auto rate_of = [&](std::size_t i) { return std::max(w.orientation * w.gamma_dot[i] / scale, floor); };
  Eigen::VectorXd x0(above_yield ? 4 : 3);
  x0[0] = std::log(a);
  x0[1] = std::log(rate_of(0)), x0[2] = std::log(rate_of(w.size() - 1));
  if (above_yield) {
    // Start: the smallest measured rate, which sits closest to the bulk's own I_b.
    double I0 = rate_of(0);
    for (std::size_t i = 0; i < w.size(); ++i) I0 = std::min(I0, rate_of(i));
    x0[3] = std::log(I0);
  }
  return x0;
}

PowerLaw BulkCreepModel::law_at(const PowerLaw& law, const Eigen::VectorXd& x) const {
  PowerLaw l = law;
  if (x.size() == 4) l.mu_c = mu_b() - law.b * std::pow(std::exp(x[3]), law.alpha);
  return l;
}

void BulkCreepModel::residuals(const PowerLaw& law, const Eigen::VectorXd& x, Eigen::VectorXd& r,
                               std::string* why) {
  Impl& m = *impl_;
  std::string broken;
  const std::vector<double> rate =
      m.window_rates(law_at(law, x), std::exp(x[0]), std::exp(x[1]), std::exp(x[2]), broken);
  r.resize(static_cast<Eigen::Index>(m.w.size()));
  if (rate.empty()) {
    r.setConstant(kNaN);
    if (why) *why = std::move(broken);
    return;
  }
  for (std::size_t i = 0; i < m.w.size(); ++i)
    r[static_cast<Eigen::Index>(i)] = (rate[i] - m.w.gamma_dot[i]) / m.sigma[i];
}

}  // namespace nlrheo
