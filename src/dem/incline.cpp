// The DEM incline's scene, packing, gravity and stop monitor (nlrheo/dem/incline.hpp).
#include "nlrheo/dem/incline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/core/value_ranges.hpp"
#include "scene_keys.hpp"

namespace nlrheo::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Angles beyond 60 degrees only throw the grains off the base; 0 has no downslope force.
constexpr double kMaxTheta = 60;
// Thinner than 2 d is not a layer; thicker than 1000 d is no DEM a machine of ours runs.
constexpr double kMinH = 2, kMaxH = 1000;
// The neighbour list's single periodic image needs L_x > 2 (2 r_max + skin) (system.hpp).
constexpr double kMinLx = 3;

double angle(ParamReader& p, const char* key) {
  const double t = p.get_double(key);
  if (!(t > 0 && t < kMaxTheta)) p.fail(key, fmt::format("must be in (0, {:g}) degrees", kMaxTheta));
  return t;
}
}  // namespace

bool scene_is_incline(ParamReader& p) {
  if (!p.has("scene.geometry")) return false;
  return p.get_choice("scene.geometry", {"shear_cell", "incline"}) == "incline";
}

InclineScene read_incline_scene(ParamReader& p) {
  InclineScene s;
  ShearCellScene& g = s.grains;
  read_grain_keys(p, g);
  s.theta = angle(p, "incline.theta");
  s.L_x = p.get("incline.L_x", rules::positive, ranges::kLength);
  if (s.L_x < kMinLx)
    p.fail("incline.L_x", fmt::format("must be >= {:g} d (the neighbour list's period)", kMinLx));
  const double area = mean_grain_area(g.polydispersity);
  if (p.has("incline.h") && p.has("dem.N")) p.fail("incline.h", "give either incline.h or dem.N, not both");
  if (p.has("dem.N")) {
    g.N = p.get_int("dem.N");
    if (g.N < 1 || g.N > 100000000) p.fail("dem.N", "must be in [1, 1e8]");
    s.h = static_cast<double>(g.N) * area / (kPhiEstimate * s.L_x);
    if (!(s.h >= kMinH && s.h <= kMaxH))
      p.fail("dem.N", fmt::format("gives a thickness h = {:.4g} d at L_x = {:g}: must be in [{:g}, {:g}] d",
                                  s.h, s.L_x, kMinH, kMaxH));
  } else {
    s.h = p.get_double("incline.h");
    if (!(s.h >= kMinH && s.h <= kMaxH))
      p.fail("incline.h", fmt::format("must be in [{:g}, {:g}] d", kMinH, kMaxH));
    g.N = std::max(1LL, std::llround(kPhiEstimate * s.L_x * s.h / area));
  }
  if (p.has("incline.theta_start") != p.has("incline.t_start"))
    p.fail(p.has("incline.theta_start") ? "incline.t_start" : "incline.theta_start",
           "incline.theta_start and incline.t_start go together (the first t_start at theta_start)");
  s.theta_start = s.theta;
  if (p.has("incline.theta_start")) {
    s.theta_start = angle(p, "incline.theta_start");
    s.t_start = p.get("incline.t_start", rules::positive, ranges::kDuration);
  }
  s.stop_ke = p.get("incline.stop_ke", s.stop_ke, rules::positive);
  s.stop_time = p.get("incline.stop_time", s.stop_time, rules::positive, ranges::kDuration);

  // The geometry in the shear cell's terms: a "cell" of height h above the base, the base its
  // bottom wall, the stiffness scale P = rho g h.
  g.H = s.h;
  g.Delta = 0;
  g.L_x = s.L_x;
  g.mode = WallMode::kFixed;
  g.P_w = s.h;
  check_dt_bound(p, g);
  read_base_shape_keys(p, g, false);
  read_roughness_key(p, g);
  read_run_measure_keys(p, g);
  if (s.t_start > g.t_transient)
    p.fail(
        "incline.t_start",
        fmt::format("must be <= run.t_transient = {:g} (the angle is set before averaging)", g.t_transient));
  return s;
}

ShearCellScene read_dem_scene(ParamReader& reader, const std::filesystem::path& scene_dir) {
  if (scene_is_incline(reader)) return read_incline_scene(reader).grains;
  return read_shear_cell_scene(reader, scene_dir);
}

State prepare_incline_packing(const InclineScene& s) {
  // The shear cell's packing for a cell of height h (its free grains and bottom wall), without
  // the top wall, which comes last in the state.
  State st = prepare_packing(s.grains);
  const std::size_t n = st.n_free + st.n_bottom;
  for (auto* v : {&st.x, &st.z, &st.vx, &st.vz, &st.w, &st.r, &st.fx, &st.fz, &st.tq}) v->resize(n);
  st.type.resize(n);
  st.n_top = 0;
  // The base surface, nominally at -h/2 in the shear cell's frame, to z = 0.
  const double shift = s.grains.half_gap();
  for (double& z : st.z) z += shift;
  return st;
}

GravityLoad gravity_load(const State& s, double theta_deg) {
  const double t = theta_deg * kPi / 180.0;
  const double sn = std::sin(t), cs = std::cos(t);
  GravityLoad g;
  g.fx.assign(s.size(), 0.0);
  g.fz.assign(s.size(), 0.0);
  g.tq.assign(s.size(), 0.0);
  for (std::size_t p = 0; p < s.n_free; ++p) {
    const double m = disk_mass(s.r[p]);
    g.fx[p] = m * sn;
    g.fz[p] = -m * cs;
  }
  return g;
}

InclineMonitor::InclineMonitor(double stop_ke, int blocks, std::uint64_t total_samples,
                               double mean_grain_mass)
    : stop_ke_(stop_ke),
      m_mean_(mean_grain_mass),
      blocks_(blocks),
      total_(std::max<std::uint64_t>(total_samples, 1)) {
  q_sum_.assign(static_cast<std::size_t>(blocks_), 0.0);
  ke_sum_.assign(static_cast<std::size_t>(blocks_), 0.0);
  count_.assign(static_cast<std::size_t>(blocks_), 0);
}

void InclineMonitor::sample(const System& sys, double t) {
  const State& s = sys.state();
  // Blocks as the profile accumulator's (measure.cpp), so errors are over the same windows.
  std::size_t b = static_cast<std::size_t>(samples_ * static_cast<std::uint64_t>(blocks_) / total_);
  b = std::min(b, static_cast<std::size_t>(blocks_ - 1));
  double q = 0;
  for (std::size_t p = 0; p < s.n_free; ++p) q += kPi * s.r[p] * s.r[p] * s.vx[p];
  q /= s.Lx;
  const double ke =
      sys.kinetic_energy() / (static_cast<double>(std::max<std::size_t>(s.n_free, 1)) * m_mean_);
  q_sum_[b] += q;
  ke_sum_[b] += ke;
  ++count_[b];
  ++samples_;
  ke_last_ = ke;
  ke_max_ = std::max(ke_max_, ke);
  if (ke < stop_ke_) {
    if (below_since_ < 0) below_since_ = t;
  } else {
    below_since_ = -1;
  }
}

bool InclineMonitor::stopped(double t_end, double stop_time) const {
  return below_since_ >= 0 && t_end - below_since_ >= stop_time - 1e-9;
}

nlohmann::json InclineMonitor::summary(double t_end, double stop_time) const {
  auto stats = [&](const std::vector<double>& sum) {
    std::vector<double> v;
    for (std::size_t b = 0; b < sum.size(); ++b)
      if (count_[b] > 0) v.push_back(sum[b] / static_cast<double>(count_[b]));
    double m = 0, q = 0;
    for (double x : v) m += x;
    if (!v.empty()) m /= static_cast<double>(v.size());
    for (double x : v) q += (x - m) * (x - m);
    const double n = static_cast<double>(v.size());
    const double err = n > 1 ? std::sqrt(q / (n - 1) / n) : std::numeric_limits<double>::quiet_NaN();
    return nlohmann::json{{"mean", m}, {"stderr", err}};
  };
  const bool stop = stopped(t_end, stop_time);
  nlohmann::json j;
  j["flow_rate"] = stats(q_sum_);
  j["flow_rate"]["note"] = "q = sum of a_i v_x,i / L_x over free grains [sqrt(g d) d], per block";
  j["kinetic_energy_per_grain"] = stats(ke_sum_);
  j["kinetic_energy_per_grain"]["last"] = ke_last_;
  j["kinetic_energy_per_grain"]["max"] = ke_max_;
  j["stop_test"] = {
      {"stop_ke", stop_ke_},
      {"stop_time", stop_time},
      {"below_since", below_since_ >= 0 ? nlohmann::json(below_since_) : nlohmann::json(nullptr)},
      {"note",
       "stopped: kinetic energy per free grain (m g d) below stop_ke at every sample "
       "of the last stop_time of the averaging window"}};
  j["stopped"] = stop;
  j["flowing"] = !stop;
  return j;
}

std::vector<double> InclineMonitor::serialize() const {
  std::vector<double> d{stop_ke_,
                        m_mean_,
                        static_cast<double>(blocks_),
                        static_cast<double>(total_),
                        static_cast<double>(samples_),
                        below_since_,
                        ke_last_,
                        ke_max_};
  d.insert(d.end(), q_sum_.begin(), q_sum_.end());
  d.insert(d.end(), ke_sum_.begin(), ke_sum_.end());
  for (auto c : count_) d.push_back(static_cast<double>(c));
  return d;
}

InclineMonitor InclineMonitor::deserialize(const std::vector<double>& d) {
  InclineMonitor m;
  if (d.size() < 8) return m;
  m.stop_ke_ = d[0];
  m.m_mean_ = d[1];
  m.blocks_ = static_cast<int>(d[2]);
  m.total_ = static_cast<std::uint64_t>(d[3]);
  m.samples_ = static_cast<std::uint64_t>(d[4]);
  m.below_since_ = d[5];
  m.ke_last_ = d[6];
  m.ke_max_ = d[7];
  const std::size_t B = static_cast<std::size_t>(m.blocks_);
  if (d.size() < 8 + 3 * B) return InclineMonitor{};
  auto at = [&](std::size_t k) { return d.begin() + static_cast<std::ptrdiff_t>(k); };
  m.q_sum_.assign(at(8), at(8 + B));
  m.ke_sum_.assign(at(8 + B), at(8 + 2 * B));
  for (std::size_t b = 0; b < B; ++b) m.count_.push_back(static_cast<std::uint64_t>(d[8 + 2 * B + b]));
  return m;
}

}  // namespace nlrheo::dem
