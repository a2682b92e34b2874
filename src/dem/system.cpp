// System (nlrheo/dem/system.hpp): construction (input checks, the time step), queries and
// energies. The internal layout is described in system_impl.hpp; stepping is in step_loop.cpp.
#include "nlrheo/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "system_impl.hpp"

namespace nlrheo::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
using detail::Body;
using detail::kSkin;
}  // namespace

double damping_ratio(double e) {
  const double l = std::log(e);
  return -l / std::sqrt(kPi * kPi + l * l);
}

double contact_time(double kn, double e, double m_eff) {
  const double zeta = damping_ratio(e);
  return kPi / (std::sqrt(kn / m_eff) * std::sqrt(1.0 - zeta * zeta));
}

System::System(State state, ContactParams contact, Drive drive, int threads)
    : impl_(std::make_unique<Impl>(std::move(state), threads)),
      state_(impl_->state),
      contact_(contact),
      drive_(drive) {
  auto& I = *impl_;
  auto& s = state_;
  const std::size_t n = s.size();
  I.n = n;
  // The pair loop addresses grains and pair forces by 32-bit byte offsets.
  if (n > (std::size_t{1} << 31) / (8 * sizeof(detail::PairForce)))
    throw InputError(fmt::format("dem::System: {} grains: too many for 32-bit pair offsets", n));
  I.nf = s.n_free;
  I.nb = s.n_bottom;
  double m_min = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double m = disk_mass(s.r[k]);
    I.r_max = std::max(I.r_max, s.r[k]);
    if (s.type[k] == GrainType::kFree) m_min = (m_min == 0) ? m : std::min(m_min, m);
    if (s.type[k] == GrainType::kBottomWall) I.M_bottom += m;
    if (s.type[k] == GrainType::kTopWall) I.M_top += m;
  }
  // The list keeps one periodic image per pair, fixed between rebuilds. It cannot miss a contact
  // (or meet a second image of the same grain) only if every other image stays farther than
  // r_i + r_j + skin, i.e. the period is at least twice that. Checked for pairs of free grains
  // (an oversized wall grain, as in the friction tests, is the caller's responsibility).
  {
    double r_free = 0;
    for (std::size_t k = 0; k < s.n_free; ++k) r_free = std::max(r_free, s.r[k]);
    const double min_period = 2.0 * (2.0 * r_free + kSkin);
    if (s.Lx < min_period || (drive.mode == WallMode::kNone && s.Lz < min_period))
      throw InputError(
          fmt::format("dem::System: periods L_x = {:g} d{}: must be at least "
                      "2 (2 r_max,free + skin) = {} d",
                      s.Lx, drive.mode == WallMode::kNone ? fmt::format(", L_z = {:g} d", s.Lz) : "",
                      std::to_string(min_period)));
  }
  if (!(contact.damp_t >= 0 && std::isfinite(contact.damp_t)))
    throw InputError(fmt::format("dem::System: damp_t = {:g}: must be finite and >= 0", contact.damp_t));
  I.zeta = damping_ratio(contact.e);
  I.kt = 0.5 * contact.kn;
  // Stiffest pair: two of the lightest free grains (m_ij = m/2); with a single free grain the
  // only pairs are with walls (m_ij = m).
  const double m_eff = (s.n_free >= 2) ? 0.5 * m_min : m_min;
  t_c_min_ = contact_time(contact.kn, contact.e, m_eff);
  dt_ = t_c_min_ / contact.n_c;
  if (drive.mode == WallMode::kVelocity) {
    s.bottom_vx = -drive.U_w;
    s.top_vx = drive.U_w;
  }
  I.ext.resize(n);
  for (std::size_t k = 0; k < n; ++k) I.ext[k] = static_cast<std::int32_t>(k);
  I.import_state();

  if (!s.x_ref.empty() && s.x_ref.size() == n) {
    // Restored state: rebuild the list from the positions of its last build, so that grain
    // order, pair order and periodic shifts are those of the uninterrupted run.
    // Without friction there is no tangential spring: a history from a frictional run would
    // only add energy that no force corresponds to.
    const std::vector<State::History> none;
    I.rebuild(true, drive.mode == WallMode::kNone, contact.mu_p > 0 ? s.history : none);
  }
  if (!s.forces_valid || I.end_share.split.empty()) invalidate_forces();
}

System::~System() = default;

int System::threads() const { return impl_->team.size(); }

std::vector<System::PhaseTimes> System::phase_times() const {
  std::vector<PhaseTimes> out;
  for (const auto& slot : impl_->phase) out.push_back(slot.t);
  return out;
}

void System::set_external_load(std::vector<double> fx, std::vector<double> fz, std::vector<double> tq,
                               bool recompute_forces) {
  auto& I = *impl_;
  const std::size_t n = state_.size();
  I.has_external = !fx.empty();
  if (I.has_external) {
    fx.resize(n, 0.0);
    fz.resize(n, 0.0);
    tq.resize(n, 0.0);
  }
  I.ext_fx = std::move(fx);
  I.ext_fz = std::move(fz);
  I.ext_tq = std::move(tq);
  if (recompute_forces) {
    invalidate_forces();
    return;
  }
  // Only the kernel's copies, in its current grain order (as import_state fills them).
  for (std::size_t q = 0; q < I.n; ++q) {
    const std::size_t e = static_cast<std::size_t>(I.ext[q]);
    I.efx[q] = I.has_external ? I.ext_fx[e] : 0.0;
    I.efz[q] = I.has_external ? I.ext_fz[e] : 0.0;
    I.etq[q] = I.has_external ? I.ext_tq[e] : 0.0;
  }
}

System::PairView System::pairs() const {
  const auto& I = *impl_;
  const std::size_t np = I.pj.size();
  I.view_sx.resize(np);
  I.view_sz.resize(np);
  I.view_fx.resize(np);
  I.view_fz.resize(np);
  for (std::size_t k = 0; k < np; ++k) {
    I.view_sx[k] = I.sx[k];
    I.view_sz[k] = I.sz[k];
    I.view_fx[k] = I.pf[k].fx;
    I.view_fz[k] = I.pf[k].fz;
  }
  return {I.pi_ext.data(),
          I.pj_ext.data(),
          I.view_sx.data(),
          I.view_sz.data(),
          I.view_fx.data(),
          I.view_fz.data(),
          np};
}

System::WallForces System::wall_forces() const {
  WallForces f{0, 0, 0, 0};
  const auto& s = state_;
  for (std::size_t p = s.n_free; p < s.n_free + s.n_bottom; ++p) {
    f.bottom_fx += s.fx[p];
    f.bottom_fz += s.fz[p];
  }
  for (std::size_t p = s.n_free + s.n_bottom; p < s.size(); ++p) {
    f.top_fx += s.fx[p];
    f.top_fz += s.fz[p];
  }
  return f;
}

double System::kinetic_energy() const {
  const auto& s = state_;
  double E = 0;
  for (std::size_t p = 0; p < s.n_free; ++p) {
    const double m = disk_mass(s.r[p]);
    const double inv_I = 2.0 / (m * s.r[p] * s.r[p]);
    E += 0.5 * m * (s.vx[p] * s.vx[p] + s.vz[p] * s.vz[p]) + 0.5 * s.w[p] * s.w[p] / inv_I;
  }
  return E;
}

double System::elastic_energy() const {
  const auto& I = *impl_;
  const bool friction = contact_.mu_p > 0;
  double E = 0;
  for (std::size_t i = 0; i < I.nf; ++i)
    for (std::int32_t kk = I.pair_start[i]; kk < I.pair_start[i + 1]; ++kk) {
      const std::size_t k = static_cast<std::size_t>(kk);
      const Body& a = I.g[i];
      const Body& b = I.g[static_cast<std::size_t>(I.pj[k])];
      const double dx = a.x - b.x + I.sx[k], dz = a.z - b.z + I.sz[k];
      const double ov = a.r + b.r - std::sqrt(dx * dx + dz * dz);
      // The tangential spring exists only with friction (mu_p = 0: no tangential force at all).
      if (ov > 0) E += 0.5 * contact_.kn * ov * ov + (friction ? 0.5 * I.kt * I.xi[k] * I.xi[k] : 0.0);
    }
  return E;
}

}  // namespace nlrheo::dem