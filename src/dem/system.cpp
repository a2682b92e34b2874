#include "nlrheo/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "thread_team.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace nlrheo::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Neighbour-list skin [d]. 0.2 d was measured ~6 % faster than 0.3 d on the paper's cell (fewer
// listed pairs that do not touch); the list is then rebuilt every ~600 steps at U_w = 0.5.
constexpr double kSkin = 0.2;
// The buffer Gaussians are dropped beyond 9 d from their centres, where exp(-81/2) = 2.6e-18
// is below the round-off of the forces they would be added to.
constexpr double kForcingRange = 9.0;
}  // namespace

double damping_ratio(double e) {
  const double l = std::log(e);
  return -l / std::sqrt(kPi * kPi + l * l);
}

double contact_time(double kn, double e, double m_eff) {
  const double zeta = damping_ratio(e);
  return kPi / (std::sqrt(kn / m_eff) * std::sqrt(1.0 - zeta * zeta));
}

struct System::Impl {
  State state;
  detail::ThreadTeam team;
  // Per-grain constants.
  std::vector<double> inv_m, inv_I, mass;
  double M_bottom = 0, M_top = 0;
  double zeta = 0, kt = 0, r_max = 0;
  // Neighbour list: pairs (i < j), never wall–wall.
  std::vector<std::int32_t> pi, pj;
  std::vector<double> sx, sz, damp, xi, pfx, pfz, pft;
  std::vector<std::int32_t> pair_start;     // first pair of grain i (pairs are grouped by i)
  std::vector<std::int32_t> inc_off, inc;   // incidence: 2k (grain is i of pair k) or 2k+1 (is j)
  // Cell-list scratch.
  std::vector<std::int32_t> cell_of, cell_start, cell_items;
  std::vector<State::History> old_history;
  std::vector<std::int32_t> fill_;
  // Per-thread scratch for the displacement check, padded against false sharing.
  struct alignas(64) Slot { double v = 0; };
  std::vector<Slot> max_disp2;
  // External loads (tests).
  std::vector<double> ext_fx, ext_fz, ext_tq;
  bool has_external = false;
  bool need_rebuild = true;

  explicit Impl(State s, int threads) : state(std::move(s)), team(threads),
      max_disp2(static_cast<std::size_t>(std::max(threads, 1))) {}

  void rebuild(const std::vector<double>& X, const std::vector<double>& Z, bool periodic_z);
  void transfer_history(const std::vector<State::History>& h);
};

System::System(State state, ContactParams contact, Drive drive, int threads)
    : impl_(std::make_unique<Impl>(std::move(state), threads)),
      state_(impl_->state), contact_(contact), drive_(drive) {
  auto& I = *impl_;
  auto& s = state_;
  const std::size_t n = s.size();
  I.inv_m.resize(n);
  I.inv_I.resize(n);
  I.mass.resize(n);
  double m_min = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double m = disk_mass(s.r[k]);
    I.mass[k] = m;
    I.inv_m[k] = 1.0 / m;
    I.inv_I[k] = 2.0 / (m * s.r[k] * s.r[k]);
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
      throw std::invalid_argument("dem::System: periods must be at least 2 (2 r_max,free + skin) = " +
                                  std::to_string(min_period) + " d");
  }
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
  const std::size_t cap = 8 * n + 16;
  for (auto* v : {&I.sx, &I.sz, &I.damp, &I.xi, &I.pfx, &I.pfz, &I.pft}) v->reserve(cap);
  I.pi.reserve(cap);
  I.pj.reserve(cap);
  I.old_history.reserve(cap);

  if (!s.x_ref.empty() && s.x_ref.size() == n) {
    // Restored state: rebuild the list from the positions of its last build, so that pair order
    // and periodic shifts are those of the uninterrupted run.
    const std::vector<double> xr = s.x_ref, zr = s.z_ref;
    I.rebuild(xr, zr, drive.mode == WallMode::kNone);
    // Without friction there is no tangential spring: a history from a frictional run would
    // only add energy that no force corresponds to.
    if (contact.mu_p > 0) I.transfer_history(s.history);
    I.need_rebuild = false;
  }
  if (!s.forces_valid) invalidate_forces();
}

System::~System() = default;

int System::threads() const { return impl_->team.size(); }

void System::Impl::rebuild(const std::vector<double>& X, const std::vector<double>& Z,
                           bool periodic_z) {
  auto& s = state;
  const std::size_t n = s.size();
  const double Lx = s.Lx, Lz = s.Lz;
  // Keep the springs of current contacts.
  old_history.clear();
  for (std::size_t k = 0; k < pi.size(); ++k)
    if (xi[k] != 0.0) old_history.push_back({pi[k], pj[k], xi[k]});

  const double cut = 2.0 * r_max + kSkin;
  const int ncx = std::max(1, static_cast<int>(std::floor(Lx / cut)));
  double zmin = 0, zmax = 0;
  if (periodic_z) {
    zmin = 0;
    zmax = Lz;
  } else if (n > 0) {
    zmin = *std::min_element(Z.begin(), Z.end());
    zmax = *std::max_element(Z.begin(), Z.end());
  }
  const int ncz = periodic_z ? std::max(1, static_cast<int>(std::floor(Lz / cut)))
                             : static_cast<int>(std::floor((zmax - zmin) / cut)) + 1;
  const bool brute = ncx < 3 || (periodic_z && ncz < 3);
  const double csx = Lx / ncx;
  const double csz = periodic_z ? Lz / ncz : cut;

  pi.clear();
  pj.clear();
  sx.clear();
  sz.clear();
  damp.clear();
  pair_start.assign(n + 1, 0);

  auto consider = [&](std::size_t i, std::size_t j) {
    if (s.type[i] != GrainType::kFree && s.type[j] != GrainType::kFree) return;
    double dx = X[i] - X[j], dz = Z[i] - Z[j];
    double shx = 0, shz = 0;
    if (dx > 0.5 * Lx) shx = -Lx;
    else if (dx < -0.5 * Lx) shx = Lx;
    if (periodic_z) {
      if (dz > 0.5 * Lz) shz = -Lz;
      else if (dz < -0.5 * Lz) shz = Lz;
    }
    dx += shx;
    dz += shz;
    const double rc = s.r[i] + s.r[j] + kSkin;
    if (dx * dx + dz * dz >= rc * rc) return;
    pi.push_back(static_cast<std::int32_t>(i));
    pj.push_back(static_cast<std::int32_t>(j));
    sx.push_back(shx);
    sz.push_back(shz);
    const double mi = mass[i], mj = mass[j];
    const double m_ij = (s.type[j] == GrainType::kFree) ? mi * mj / (mi + mj) : mi;
    damp.push_back(2.0 * zeta * std::sqrt(m_ij * (2.0 * kt)));
  };

  if (brute) {
    for (std::size_t i = 0; i < n; ++i) {
      pair_start[i] = static_cast<std::int32_t>(pi.size());
      for (std::size_t j = i + 1; j < n; ++j) consider(i, j);
    }
  } else {
    const std::size_t ncell = static_cast<std::size_t>(ncx) * static_cast<std::size_t>(ncz);
    cell_of.resize(n);
    cell_start.assign(ncell + 1, 0);
    cell_items.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      int cx = static_cast<int>(X[i] / csx);
      cx = std::clamp(cx, 0, ncx - 1);
      int cz = static_cast<int>((Z[i] - zmin) / csz);
      cz = std::clamp(cz, 0, ncz - 1);
      cell_of[i] = cz * ncx + cx;
      ++cell_start[static_cast<std::size_t>(cell_of[i]) + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
    {
      std::vector<std::int32_t>& fill = fill_;
      fill.assign(cell_start.begin(), cell_start.end() - 1);
      for (std::size_t i = 0; i < n; ++i)
        cell_items[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] =
            static_cast<std::int32_t>(i);
    }
    for (std::size_t i = 0; i < n; ++i) {
      pair_start[i] = static_cast<std::int32_t>(pi.size());
      const int cx = cell_of[i] % ncx, cz = cell_of[i] / ncx;
      for (int oz = -1; oz <= 1; ++oz) {
        int qz = cz + oz;
        if (periodic_z) qz = (qz + ncz) % ncz;
        else if (qz < 0 || qz >= ncz) continue;
        for (int ox = -1; ox <= 1; ++ox) {
          const int qx = (cx + ox + ncx) % ncx;
          const std::size_t c = static_cast<std::size_t>(qz * ncx + qx);
          for (std::int32_t a = cell_start[c]; a < cell_start[c + 1]; ++a) {
            const std::size_t j = static_cast<std::size_t>(cell_items[static_cast<std::size_t>(a)]);
            if (j > i) consider(i, j);
          }
        }
      }
    }
  }
  pair_start[n] = static_cast<std::int32_t>(pi.size());
  const std::size_t np = pi.size();
  xi.assign(np, 0.0);
  pfx.assign(np, 0.0);
  pfz.assign(np, 0.0);
  pft.assign(np, 0.0);
  transfer_history(old_history);

  // Incidence of each grain as the second grain j of a pair, in pair order.
  inc_off.assign(n + 1, 0);
  for (std::size_t k = 0; k < np; ++k) ++inc_off[static_cast<std::size_t>(pj[k]) + 1];
  for (std::size_t i = 0; i < n; ++i) inc_off[i + 1] += inc_off[i];
  inc.resize(np);
  fill_.assign(inc_off.begin(), inc_off.end() - 1);
  for (std::size_t k = 0; k < np; ++k)
    inc[static_cast<std::size_t>(fill_[static_cast<std::size_t>(pj[k])]++)] = static_cast<std::int32_t>(k);
  s.x_ref = X;
  s.z_ref = Z;
}

void System::Impl::transfer_history(const std::vector<State::History>& h) {
  for (const auto& c : h) {
    const std::size_t i = static_cast<std::size_t>(c.i);
    if (i + 1 >= pair_start.size()) continue;
    for (std::int32_t k = pair_start[i]; k < pair_start[i + 1]; ++k)
      if (pj[static_cast<std::size_t>(k)] == c.j) {
        xi[static_cast<std::size_t>(k)] = c.xi;
        break;
      }
  }
}


namespace {

// Everything the step loop reads, gathered once so that the loop works on raw pointers.
struct Kernel {
  double* __restrict x; double* __restrict z; double* __restrict vx; double* __restrict vz;
  double* __restrict w; double* __restrict fx; double* __restrict fz; double* __restrict tq;
  const double* __restrict r; const double* __restrict inv_m; const double* __restrict inv_I;
  const double* __restrict mass; const double* __restrict xr; const double* __restrict zr;
  const std::int32_t* __restrict pi; const std::int32_t* __restrict pj;
  const double* __restrict sx; const double* __restrict sz; const double* __restrict damp;
  double* __restrict xi; double* __restrict pfx; double* __restrict pfz; double* __restrict pft;
  const std::int32_t* __restrict inc_off; const std::int32_t* __restrict inc;
  const std::int32_t* __restrict pair_start;
  const double* __restrict ext_fx; const double* __restrict ext_fz; const double* __restrict ext_tq;
  double kn, kt, mu, dt, g, z_c;
};

// sqrt without the errno branch that std::sqrt carries under the default -fmath-errno (the
// argument is never negative here).
inline double sqrt_nonneg(double v) {
#if defined(__SSE2__)
  return _mm_cvtsd_f64(_mm_sqrt_sd(_mm_setzero_pd(), _mm_set_sd(v)));
#else
  return std::sqrt(v);
#endif
}

// Contact forces of the pairs of grains [b, e) (pairs are grouped by their first grain i).
// The force on i is summed here in pair order and stored; the force on j is written per pair
// and gathered by j later (gather), so no two threads ever add to the same grain and the sums
// do not depend on the thread count.
// Branch-free: in a dense packing about half of the listed pairs touch, in no predictable
// order, and a mispredicted branch costs more than the arithmetic of a non-touching pair.
template <bool Friction>
inline void pair_forces(const Kernel& K, std::size_t b, std::size_t e) {
  const double inv_kt = 1.0 / K.kt;
  for (std::size_t i = b; i < e; ++i) {
    const double xi_ = K.x[i], zi = K.z[i], ri = K.r[i], vxi = K.vx[i], vzi = K.vz[i];
    const double rwi = ri * K.w[i];
    double fx = 0, fz = 0, ft = 0;
    for (std::int32_t kk = K.pair_start[i]; kk < K.pair_start[i + 1]; ++kk) {
      const std::size_t k = static_cast<std::size_t>(kk);
      const std::size_t j = static_cast<std::size_t>(K.pj[k]);
      const double dx = xi_ - K.x[j] + K.sx[k];
      const double dz = zi - K.z[j] + K.sz[k];
      const double rs = ri + K.r[j];
      const double d2 = dx * dx + dz * dz;
      const bool touch = d2 < rs * rs;
      const double dist = sqrt_nonneg(std::max(d2, 1e-300));
      const double inv = 1.0 / dist;
      const double nx = dx * inv, nz = dz * inv;
      const double dvx = vxi - K.vx[j], dvz = vzi - K.vz[j];
      const double vn = dvx * nx + dvz * nz;
      const double Fn = touch ? K.kn * (rs - dist) - K.damp[k] * vn : 0.0;
      if constexpr (Friction) {
        const double vt = dvz * nx - dvx * nz - (rwi + K.r[j] * K.w[j]);
        const double s0 = touch ? K.xi[k] + vt * K.dt : 0.0;
        const double Ft0 = -K.kt * s0;
        const double cap = K.mu * (Fn > 0 ? Fn : 0.0);
        const bool slide = std::fabs(Ft0) > cap;
        const double Ft = slide ? std::copysign(cap, Ft0) : Ft0;
        K.xi[k] = slide ? -Ft * inv_kt : s0;
        const double px = Fn * nx - Ft * nz, pz = Fn * nz + Ft * nx;
        K.pft[k] = Ft;
        K.pfx[k] = px;
        K.pfz[k] = pz;
        fx += px;
        fz += pz;
        ft += Ft;
      } else {
        const double px = Fn * nx, pz = Fn * nz;
        K.pfx[k] = px;
        K.pfz[k] = pz;
        fx += px;
        fz += pz;
      }
    }
    K.fx[i] = fx;
    K.fz[i] = fz;
    K.tq[i] = ft;  // sum of F_t over i's pairs; gather adds j's and multiplies by -r
  }
}

// Adds to grains [b, e) the forces of the pairs where they are the second grain j, in the
// fixed order of the incidence list, and turns the summed tangential forces into torques.
// Grains without pairs as i (walls) start from zero.
template <bool Friction>
inline void gather(const Kernel& K, std::size_t b, std::size_t e, std::size_t n_with_pairs) {
  for (std::size_t p = b; p < e; ++p) {
    double fx = 0, fz = 0, ft = 0;
    if (p < n_with_pairs) {
      fx = K.fx[p];
      fz = K.fz[p];
      ft = K.tq[p];
    }
    for (std::int32_t a = K.inc_off[p]; a < K.inc_off[p + 1]; ++a) {
      const std::size_t k = static_cast<std::size_t>(K.inc[a]);
      fx -= K.pfx[k];
      fz -= K.pfz[k];
      if constexpr (Friction) ft += K.pft[k];
    }
    K.fx[p] = fx;
    K.fz[p] = fz;
    K.tq[p] = Friction ? -K.r[p] * ft : 0.0;
  }
}

template <bool Forcing, bool External>
inline void body_forces(const Kernel& K, std::size_t b, std::size_t e) {
  if constexpr (Forcing) {
    for (std::size_t p = b; p < e; ++p) {
      const double d1 = K.z[p] - K.z_c, d2 = K.z[p] + K.z_c;
      double f = 0;
      if (std::fabs(d1) < kForcingRange) f -= std::exp(-0.5 * d1 * d1);
      if (std::fabs(d2) < kForcingRange) f += std::exp(-0.5 * d2 * d2);
      K.fz[p] += K.mass[p] * K.g * f;
    }
  }
  if constexpr (External) {
    for (std::size_t p = b; p < e; ++p) {
      K.fx[p] += K.ext_fx[p];
      K.fz[p] += K.ext_fz[p];
      K.tq[p] += K.ext_tq[p];
    }
  }
}

}  // namespace

void System::set_external_load(std::vector<double> fx, std::vector<double> fz,
                               std::vector<double> tq) {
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
  invalidate_forces();
}

namespace {

struct Stepper {
  System::Impl* I;
  State* s;
  ContactParams c;
  Drive d;
  double dt;

  Kernel kernel() {
    Kernel K{};
    K.x = s->x.data(); K.z = s->z.data(); K.vx = s->vx.data(); K.vz = s->vz.data();
    K.w = s->w.data(); K.fx = s->fx.data(); K.fz = s->fz.data(); K.tq = s->tq.data();
    K.r = s->r.data(); K.inv_m = I->inv_m.data(); K.inv_I = I->inv_I.data();
    K.mass = I->mass.data(); K.xr = s->x_ref.data(); K.zr = s->z_ref.data();
    K.pi = I->pi.data(); K.pj = I->pj.data(); K.sx = I->sx.data(); K.sz = I->sz.data();
    K.damp = I->damp.data(); K.xi = I->xi.data(); K.pfx = I->pfx.data(); K.pfz = I->pfz.data();
    K.pft = I->pft.data(); K.inc_off = I->inc_off.data(); K.inc = I->inc.data();
    K.pair_start = I->pair_start.data();
    K.ext_fx = I->ext_fx.data(); K.ext_fz = I->ext_fz.data(); K.ext_tq = I->ext_tq.data();
    K.kn = c.kn; K.kt = I->kt; K.mu = c.mu_p; K.dt = dt; K.g = d.g; K.z_c = d.z_c;
    return K;
  }

  // Wraps positions into the box and rebuilds the neighbour list (serial, rare).
  void rebuild_now() {
    const bool pz = d.mode == WallMode::kNone;
    for (std::size_t p = 0; p < s->size(); ++p) {
      if (s->x[p] >= s->Lx) s->x[p] -= s->Lx;
      else if (s->x[p] < 0) s->x[p] += s->Lx;
      if (pz) {
        if (s->z[p] >= s->Lz) s->z[p] -= s->Lz;
        else if (s->z[p] < 0) s->z[p] += s->Lz;
      }
    }
    I->rebuild(s->x, s->z, pz);
  }

  // Wall kick by half a step from the current wall forces (serial).
  template <WallMode M>
  void wall_kick(bool end_of_step) {
    if constexpr (M == WallMode::kNone) return;
    else {
      const double hdt = 0.5 * dt;
      double top_fz = 0;
      for (std::size_t p = s->n_free + s->n_bottom; p < s->size(); ++p) top_fz += s->fz[p];
      s->top_vz += (top_fz - d.P_w * s->Lx) / I->M_top * hdt;
      if (end_of_step) {
        s->sum_top_fz += top_fz;
        ++s->sum_steps;
      }
      if constexpr (M == WallMode::kStress) {
        double bfx = 0, tfx = 0;
        for (std::size_t p = s->n_free; p < s->n_free + s->n_bottom; ++p) bfx += s->fx[p];
        for (std::size_t p = s->n_free + s->n_bottom; p < s->size(); ++p) tfx += s->fx[p];
        s->bottom_vx += (bfx - d.tau * s->Lx) / I->M_bottom * hdt;
        s->top_vx += (tfx + d.tau * s->Lx) / I->M_top * hdt;
        if (end_of_step) {
          s->sum_top_fx += tfx;
          s->sum_bottom_fx += bfx;
        }
      }
    }
  }

  template <bool Friction, bool Forcing, bool External, WallMode M>
  std::uint64_t run(std::uint64_t nsteps, const volatile int* stop) {
    auto& team = I->team;
    const int nt = team.size();
    const std::size_t n = s->size();
    const std::size_t nf = s->n_free;
    const double half_skin2 = 0.25 * kSkin * kSkin;
    std::uint64_t done = 0;
    if (nsteps == 0) return 0;

    // Two meeting points per step: after the drift (all positions known) and after the pair
    // forces (all pair forces known). Everything else touches only a thread's own grains; thread
    // 0 owns the walls and the wall bookkeeping, so no other barrier is needed.
    bool stop_requested = false;
    std::function<void(int)> body = [&](int tid) {
      Kernel K = kernel();
      std::size_t fb, fe;
      detail::ThreadTeam::share(nf, tid, nt, fb, fe);
      const std::size_t wb = tid == 0 ? nf : n, we = n;  // walls: thread 0
      const double hdt = 0.5 * dt;
      for (std::uint64_t k = 0; k < nsteps; ++k) {
        // Phase 1: first kick and drift of own grains.
        double md = 0;
        for (std::size_t p = fb; p < fe; ++p) {
          K.vx[p] += K.fx[p] * K.inv_m[p] * hdt;
          K.vz[p] += K.fz[p] * K.inv_m[p] * hdt;
          K.w[p] += K.tq[p] * K.inv_I[p] * hdt;
          K.x[p] += K.vx[p] * dt;
          K.z[p] += K.vz[p] * dt;
          const double ex = K.x[p] - K.xr[p], ez = K.z[p] - K.zr[p];
          md = std::max(md, ex * ex + ez * ez);
        }
        if constexpr (M != WallMode::kNone) {
          if (tid == 0) {
            stop_requested = stop != nullptr && *stop != 0;
            wall_kick<M>(false);
            s->top_dz += s->top_vz * dt;
            const double bvx = s->bottom_vx, tvx = s->top_vx, tvz = s->top_vz;
            const std::size_t top0 = nf + s->n_bottom;
            for (std::size_t p = wb; p < we; ++p) {
              const bool top = p >= top0;
              K.vx[p] = top ? tvx : bvx;
              K.vz[p] = top ? tvz : 0.0;
              K.x[p] += K.vx[p] * dt;
              K.z[p] += K.vz[p] * dt;
              const double ex = K.x[p] - K.xr[p], ez = K.z[p] - K.zr[p];
              md = std::max(md, ex * ex + ez * ez);
            }
          }
        } else {
          if (tid == 0) stop_requested = stop != nullptr && *stop != 0;
        }
        I->max_disp2[static_cast<std::size_t>(tid)].v = md;
        team.barrier(tid);
        // Every thread reaches the same decisions from the same numbers.
        const bool last = stop_requested || k + 1 == nsteps;
        double mx = 0;
        for (int t = 0; t < nt; ++t) mx = std::max(mx, I->max_disp2[static_cast<std::size_t>(t)].v);
        if (mx > half_skin2) {
          if (tid == 0) rebuild_now();
          team.barrier(tid);
          K = kernel();
        }
        // Phase 2: pair forces of own grains (as first grain of a pair).
        pair_forces<Friction>(K, fb, fe);
        team.barrier(tid);
        // Phase 3: gather, body forces and second kick of own grains; walls on thread 0.
        gather<Friction>(K, fb, fe, nf);
        body_forces<Forcing, External>(K, fb, fe);
        for (std::size_t p = fb; p < fe; ++p) {
          K.vx[p] += K.fx[p] * K.inv_m[p] * hdt;
          K.vz[p] += K.fz[p] * K.inv_m[p] * hdt;
          K.w[p] += K.tq[p] * K.inv_I[p] * hdt;
        }
        if (tid == 0) {
          if constexpr (M != WallMode::kNone) {
            gather<Friction>(K, wb, we, nf);
            wall_kick<M>(true);
          }
          ++done;
          ++s->step;
        }
        if (last) break;
      }
    };
    team.run(body);
    return done;
  }
};

}  // namespace

void System::invalidate_forces() {
  auto& I = *impl_;
  Stepper st{&I, &state_, contact_, drive_, dt_};
  st.rebuild_now();
  I.need_rebuild = false;
  Kernel K = st.kernel();
  const std::size_t n = state_.size();
  state_.fx.assign(n, 0.0);
  state_.fz.assign(n, 0.0);
  state_.tq.assign(n, 0.0);
  K.fx = state_.fx.data();
  K.fz = state_.fz.data();
  K.tq = state_.tq.data();
  // Initial forces with zero increment of the tangential springs.
  Kernel K0 = K;
  K0.dt = 0;
  if (contact_.mu_p > 0) pair_forces<true>(K0, 0, state_.n_free);
  else pair_forces<false>(K0, 0, state_.n_free);
  if (contact_.mu_p > 0) gather<true>(K, 0, n, state_.n_free);
  else gather<false>(K, 0, n, state_.n_free);
  const bool forcing = drive_.mode != WallMode::kNone && drive_.g != 0;
  if (forcing && I.has_external) body_forces<true, true>(K, 0, state_.n_free);
  else if (forcing) body_forces<true, false>(K, 0, state_.n_free);
  else if (I.has_external) body_forces<false, true>(K, 0, state_.n_free);
  state_.forces_valid = true;
}

std::uint64_t System::advance(std::uint64_t n, const volatile int* stop) {
  auto& I = *impl_;
  if (!state_.forces_valid) invalidate_forces();
  Stepper st{&I, &state_, contact_, drive_, dt_};
  const bool fr = contact_.mu_p > 0;
  const bool fo = drive_.mode != WallMode::kNone && drive_.g != 0;
  const bool ex = I.has_external;
  // One instantiation per combination: the choice is made here, once, not in the loops.
  auto by_mode = [&](auto fr_tag, auto fo_tag, auto ex_tag) -> std::uint64_t {
    constexpr bool f = decltype(fr_tag)::value, o = decltype(fo_tag)::value,
                   x = decltype(ex_tag)::value;
    switch (drive_.mode) {
      case WallMode::kNone: return st.run<f, o, x, WallMode::kNone>(n, stop);
      case WallMode::kVelocity: return st.run<f, o, x, WallMode::kVelocity>(n, stop);
      case WallMode::kStress: return st.run<f, o, x, WallMode::kStress>(n, stop);
    }
    return 0;
  };
  using T = std::true_type;
  using F = std::false_type;
  std::uint64_t done = 0;
  if (fr) {
    if (fo) done = ex ? by_mode(T{}, T{}, T{}) : by_mode(T{}, T{}, F{});
    else done = ex ? by_mode(T{}, F{}, T{}) : by_mode(T{}, F{}, F{});
  } else {
    if (fo) done = ex ? by_mode(F{}, T{}, T{}) : by_mode(F{}, T{}, F{});
    else done = ex ? by_mode(F{}, F{}, T{}) : by_mode(F{}, F{}, F{});
  }
  // Keep the reference for checkpoints: the history of current contacts.
  state_.history.clear();
  for (std::size_t k = 0; k < I.pi.size(); ++k)
    if (I.xi[k] != 0.0) state_.history.push_back({I.pi[k], I.pj[k], I.xi[k]});
  return done;
}

System::PairView System::pairs() const {
  const auto& I = *impl_;
  return {I.pi.data(), I.pj.data(), I.sx.data(), I.sz.data(), I.pfx.data(), I.pfz.data(),
          I.pi.size()};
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
  const auto& I = *impl_;
  double E = 0;
  for (std::size_t p = 0; p < s.n_free; ++p)
    E += 0.5 * I.mass[p] * (s.vx[p] * s.vx[p] + s.vz[p] * s.vz[p]) +
         0.5 * s.w[p] * s.w[p] / I.inv_I[p];
  return E;
}

double System::elastic_energy() const {
  const auto& s = state_;
  const auto& I = *impl_;
  const bool friction = contact_.mu_p > 0;
  double E = 0;
  for (std::size_t k = 0; k < I.pi.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(I.pi[k]), j = static_cast<std::size_t>(I.pj[k]);
    const double dx = s.x[i] - s.x[j] + I.sx[k], dz = s.z[i] - s.z[j] + I.sz[k];
    const double ov = s.r[i] + s.r[j] - std::sqrt(dx * dx + dz * dz);
    // The tangential spring exists only with friction (mu_p = 0: no tangential force at all).
    if (ov > 0)
      E += 0.5 * contact_.kn * ov * ov + (friction ? 0.5 * I.kt * I.xi[k] * I.xi[k] : 0.0);
  }
  return E;
}

}  // namespace nlrheo::dem
