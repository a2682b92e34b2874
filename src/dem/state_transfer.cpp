// State (the caller's order, system.hpp) <-> the kernel's internal arrays (system_impl.hpp), and
// the tangential springs of the current list as State history.
#include <algorithm>

#include "system_impl.hpp"

namespace nlrheo::dem {

// State (caller's order) -> internal arrays, in the current internal order.
void System::Impl::import_state() {
  const auto& s = state;
  auto at = [&](const std::vector<double>& v, std::size_t e) { return v.size() == n ? v[e] : 0.0; };
  const bool has_ref = s.x_ref.size() == n && s.z_ref.size() == n;
  g.resize(n);
  f.resize(n);
  ref.resize(n);
  for (auto* v : {&tq, &mass, &efx, &efz, &etq, &bf}) v->resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    const std::size_t e = static_cast<std::size_t>(ext[q]);
    const double m = disk_mass(s.r[e]);
    g[q] = {s.x[e], s.z[e], s.vx[e], s.vz[e], s.w[e], s.r[e], 1.0 / m, 2.0 / (m * s.r[e] * s.r[e])};
    mass[q] = m;
    f[q] = {at(s.fx, e), at(s.fz, e)};
    tq[q] = at(s.tq, e);
    ref[q] = has_ref ? Vec2{s.x_ref[e], s.z_ref[e]} : Vec2{s.x[e], s.z[e]};
    efx[q] = at(ext_fx, e);
    efz[q] = at(ext_fz, e);
    etq[q] = at(ext_tq, e);
  }
}

std::vector<State::History> System::Impl::current_history() const {
  std::vector<State::History> h;
  for (std::size_t k = 0; k < xi.size(); ++k)
    if (xi[k] != 0.0) {
      const std::int32_t a = pi_ext[k], b = pj_ext[k];
      h.push_back({std::min(a, b), std::max(a, b), xi[k]});
    }
  return h;
}

// Internal arrays -> State. The tangential spring of a pair does not depend on which grain is
// called i (swapping them flips both n and t, and v_t is unchanged), so the history is kept
// with i < j in State order.
void System::Impl::export_state() {
  auto& s = state;
  for (auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.x_ref, &s.z_ref}) v->resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    const std::size_t e = static_cast<std::size_t>(ext[q]);
    s.x[e] = g[q].x;
    s.z[e] = g[q].z;
    s.vx[e] = g[q].vx;
    s.vz[e] = g[q].vz;
    s.w[e] = g[q].w;
    s.fx[e] = f[q].x;
    s.fz[e] = f[q].z;
    s.tq[e] = tq[q];
    s.x_ref[e] = ref[q].x;
    s.z_ref[e] = ref[q].z;
  }
  s.history = current_history();
}

// New internal position q holds the grain that was at ord[q].
void System::Impl::permute(const std::vector<std::int32_t>& ord) {
  auto apply = [&](auto& v) {
    auto t = v;
    for (std::size_t q = 0; q < n; ++q) v[q] = t[static_cast<std::size_t>(ord[q])];
  };
  apply(g);
  apply(f);
  apply(ref);
  apply(tq);
  apply(mass);
  apply(efx);
  apply(efz);
  apply(etq);
  apply(ext);
}

}  // namespace nlrheo::dem
