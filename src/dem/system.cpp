#include "nlrheo/dem/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "kernel.hpp"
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

// Layout. The kernel works on its own copy of the grains, in an internal order: free grains
// sorted by neighbour-list cell (rows of cells in z, x within a row) at every list rebuild, so
// that the neighbours of a grain are a few hundred bytes away and each thread's grains form a
// compact slab; wall grains keep their places after the free grains. What the pair loop reads of
// a grain (position, velocity, spin, radius; and its inverse mass and inertia) is one 64-byte
// record (kernel.hpp), loaded whole and transposed by the W-lane pair loop; what it reads of a
// pair (indices, shift, damping, spring) are arrays in pair order, W pairs per vector load, and
// it writes one force record per pair. The integration works on (x, z) pairs with SSE2. State
// keeps the caller's order: it is read at construction and by invalidate_forces(), and written
// back at the end of advance(). The
// order is a function of the positions at the last rebuild only (State::x_ref, z_ref; ties in
// a cell by grain number), so a run restored from a checkpoint finds the same order, pair list
// and summation order.
namespace {
using detail::Body;
struct Vec2 { double x, z; };
struct PairGeo { double sx, sz, damp, xi; };  // a pair while the list is built
}  // namespace

struct System::Impl {
  State state;
  detail::ThreadTeam team;
  std::size_t n = 0, nf = 0, nb = 0;
  // Per grain, internal order.
  std::vector<Body> g;
  std::vector<Vec2> f, ref;              // forces; positions at the last list build
  std::vector<double> tq, mass;
  std::vector<double> efx, efz, etq;     // external loads (tests)
  std::vector<double> bf;                // buffer forcing term of the step (z), per grain
  std::vector<std::int32_t> ext;         // internal index -> State index
  double M_bottom = 0, M_top = 0;
  double zeta = 0, kt = 0, r_max = 0;
  // Neighbour list: pairs (i < j in internal order), never wall–wall, so i is always a free
  // grain. Grouped by i (CSR: pairs of i are pair_start[i] .. pair_start[i+1]), j ascending.
  // Per pair, in pair order: j, i and j as byte offsets into g (the pair loop's indices), the
  // periodic shift, dashpot and tangential spring, and the pair's force record (kernel.hpp;
  // zero when not touching).
  std::vector<std::int32_t> pair_start, pj, pi_off, pj_off;
  std::vector<double> sx, sz, damp, xi;
  std::vector<detail::PairForce> pf;
  // Pairs by their second grain (CSR inc_off; inc[a] = pair index, in pair order within a j):
  // the gather subtracts these from j's force.
  std::vector<std::int32_t> inc_off, inc;
  // The same, per chunk of free grains, as the W-lane gather's table (kernel.hpp GatherArgs),
  // and its output: each free grain's sums of pair forces.
  std::vector<std::int32_t> entry, chunk_at;
  std::vector<detail::ForceSum> sums;
  std::vector<std::int32_t> pi_ext, pj_ext;  // State indices of each pair (pairs(), history)
  // pairs(): the per-pair view in pair order, filled on request.
  mutable std::vector<double> view_sx, view_sz, view_fx, view_fz;
  // Scratch.
  std::vector<std::int32_t> cell_of, cell_start, cell_items, cell_walls, fill, order, tmpi;
  struct Pos { double x, z, r, pad; };
  std::vector<Pos> pos;
  struct Grid { bool periodic_z, brute; int ncx, ncz; };
  Grid grid{};
  // Pairs found by each thread during a rebuild (count of them; the vectors have slack), where
  // they go in the list (base), and per grain j where the thread's pairs with second grain j go
  // in inc (counted first).
  struct alignas(64) PairBuf {
    std::vector<std::int32_t> pj;
    std::vector<PairGeo> geo;
    std::size_t count = 0, base = 0;
    std::vector<std::int32_t> inc_at;
  };
  std::vector<PairBuf> pair_buf;
  int pair_parts = 1;
  std::vector<State::History> carried;  // springs carried over a rebuild in the step loop
  // The springs to carry over (index_history), by first State index i: those of i are
  // hist_keys[hist_off[i] .. hist_off[i+1]); hist_off empty: none.
  struct Key { std::int32_t b; double xi; };
  std::vector<Key> hist_keys;
  std::vector<std::int32_t> hist_off, hist_fill;
  // Per-thread scratch for the displacement check, padded against false sharing.
  struct alignas(64) Slot { double v = 0; };
  std::vector<Slot> max_disp2;
  // Thread shares of the free grains, one per phase of a step (results do not depend on them):
  // the pair phase (pair forces and forcing terms, between the two barriers) and the end phase
  // (gather, body forces, kicks and drift; thread 0 also does the walls). Each phase is balanced
  // on its own: one split balancing the sum left each thread idle ~1 us per step at one of the
  // barriers (thread 0's end phase, with the walls, was longer, so thread 1 got more pairs).
  // Per phase: the cuts (split[t] .. split[t+1] is thread t's), each thread's seconds at work in
  // the phase since the last rebuild (step loop), the model cost of its share, and its measured
  // rate (model cost per second, smoothed).
  struct Shares {
    std::vector<std::size_t> split;
    std::vector<Slot> busy;
    std::vector<double> cost, rate;
  };
  Shares pair_share, end_share;
  // Per thread: where its stepping time went (System::phase_times), padded against false sharing.
  struct alignas(64) PhaseSlot { System::PhaseTimes t; };
  std::vector<PhaseSlot> phase;
  std::vector<double> ext_fx, ext_fz, ext_tq;  // external loads, State order
  bool has_external = false;

  explicit Impl(State s, int threads) : state(std::move(s)), team(threads),
      max_disp2(static_cast<std::size_t>(std::max(threads, 1))) {
    const std::size_t nt = static_cast<std::size_t>(std::max(threads, 1));
    pair_buf.resize(nt);
    phase.resize(nt);
    for (Shares* S : {&pair_share, &end_share}) {
      S->busy.resize(nt);
      S->cost.assign(nt, 0.0);
      S->rate.assign(nt, 1.0);
    }
  }

  void import_state();
  void export_state();
  void rebuild(bool geometry_from_ref, bool periodic_z, const std::vector<State::History>& h);
  // rebuild() in parts, so that the team can share them (Stepper::rebuild_now).
  void rebuild_sort(bool geometry_from_ref, bool periodic_z, int parts);
  void index_history(const std::vector<State::History>& h);
  void rebuild_pairs(int t);
  void rebuild_finish(int t, bool geometry_from_ref, const std::function<void()>& sync);
  void wrap(bool periodic_z);
  std::vector<State::History> current_history() const;
  void permute(const std::vector<std::int32_t>& order);
  template <class Cost>
  void balance(Shares& S, Cost cost, double cost_thread0, std::size_t grain);
};

System::System(State state, ContactParams contact, Drive drive, int threads)
    : impl_(std::make_unique<Impl>(std::move(state), threads)),
      state_(impl_->state), contact_(contact), drive_(drive) {
  auto& I = *impl_;
  auto& s = state_;
  const std::size_t n = s.size();
  I.n = n;
  // The pair loop addresses grains and pair forces by 32-bit byte offsets.
  if (n > (std::size_t{1} << 31) / (8 * sizeof(detail::PairForce)))
    throw std::invalid_argument("dem::System: too many grains for 32-bit pair offsets");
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
      throw std::invalid_argument("dem::System: periods must be at least 2 (2 r_max,free + skin) = " +
                                  std::to_string(min_period) + " d");
  }
  if (!(contact.damp_t >= 0 && std::isfinite(contact.damp_t)))
    throw std::invalid_argument("dem::System: damp_t must be finite and >= 0");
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
  for (auto* v : {&s.x, &s.z, &s.vx, &s.vz, &s.w, &s.fx, &s.fz, &s.tq, &s.x_ref, &s.z_ref})
    v->resize(n);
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

void System::Impl::wrap(bool periodic_z) {
  const double Lx = state.Lx, Lz = state.Lz;
  for (std::size_t p = 0; p < n; ++p) {
    double& x = g[p].x;
    double& z = g[p].z;
    if (x >= Lx) x -= Lx;
    else if (x < 0) x += Lx;
    if (periodic_z) {
      if (z >= Lz) z -= Lz;
      else if (z < 0) z += Lz;
    }
  }
}

// New internal position q holds the grain that was at ord[q].
void System::Impl::permute(const std::vector<std::int32_t>& ord) {
  auto apply = [&](auto& v) {
    auto t = v;
    for (std::size_t q = 0; q < n; ++q) v[q] = t[static_cast<std::size_t>(ord[q])];
  };
  apply(g); apply(f); apply(ref); apply(tq); apply(mass);
  apply(efx); apply(efz); apply(etq); apply(ext);
}

// Sorts the free grains by cell and rebuilds the neighbour list from the current positions
// (geometry_from_ref: from ref, the positions of a previous build being restored), carrying
// over the tangential springs h (pairs in State indices, i < j).
void System::Impl::rebuild(bool geometry_from_ref, bool periodic_z,
                           const std::vector<State::History>& h) {
  rebuild_sort(geometry_from_ref, periodic_z, 1);
  index_history(h);
  rebuild_pairs(0);
  rebuild_finish(0, geometry_from_ref, [] {});
}

// Springs carried over a rebuild: h (pairs in State indices, i < j) bucketed by i, so that each
// new pair looks its key up among the few entries of its bucket. Touches nothing that
// rebuild_sort does, so that another thread can do this meanwhile.
void System::Impl::index_history(const std::vector<State::History>& h) {
  hist_off.clear();
  if (h.empty()) return;
  hist_off.assign(n + 1, 0);
  for (const auto& c : h)
    if (c.i >= 0 && static_cast<std::size_t>(c.i) < n) ++hist_off[static_cast<std::size_t>(c.i) + 1];
  for (std::size_t e = 0; e < n; ++e) hist_off[e + 1] += hist_off[e];
  hist_keys.resize(static_cast<std::size_t>(hist_off[n]));
  hist_fill.assign(hist_off.begin(), hist_off.end() - 1);
  for (const auto& c : h)
    if (c.i >= 0 && static_cast<std::size_t>(c.i) < n)
      hist_keys[static_cast<std::size_t>(hist_fill[static_cast<std::size_t>(c.i)]++)] = {c.j, c.xi};
}

// Rebuild, part 1 (one thread): the new order of the grains and the cell lists; the pair search
// is then done in `parts` parts (threads).
void System::Impl::rebuild_sort(bool geometry_from_ref, bool periodic_z, int parts) {
  Grid& G = grid;
  pair_parts = parts;
  const double Lx = state.Lx, Lz = state.Lz;
  auto X = [&](std::size_t i) { return geometry_from_ref ? ref[i].x : g[i].x; };
  auto Z = [&](std::size_t i) { return geometry_from_ref ? ref[i].z : g[i].z; };

  const double cut = 2.0 * r_max + kSkin;
  const int ncx = std::max(1, static_cast<int>(std::floor(Lx / cut)));
  double zmin = 0, zmax = 0;
  if (periodic_z) {
    zmin = 0;
    zmax = Lz;
  } else if (n > 0) {
    zmin = zmax = Z(0);
    for (std::size_t i = 1; i < n; ++i) {
      zmin = std::min(zmin, Z(i));
      zmax = std::max(zmax, Z(i));
    }
  }
  const int ncz = periodic_z ? std::max(1, static_cast<int>(std::floor(Lz / cut)))
                             : static_cast<int>(std::floor((zmax - zmin) / cut)) + 1;
  G = {periodic_z, ncx < 3 || (periodic_z && ncz < 3), ncx, ncz};
  const double csx = Lx / ncx;
  const double csz = periodic_z ? Lz / ncz : cut;
  const std::size_t ncell = static_cast<std::size_t>(ncx) * static_cast<std::size_t>(ncz);
  auto cell_index = [&](std::size_t i) {
    int cx = static_cast<int>(X(i) / csx);
    cx = std::clamp(cx, 0, ncx - 1);
    int cz = static_cast<int>((Z(i) - zmin) / csz);
    cz = std::clamp(cz, 0, ncz - 1);
    return cz * ncx + cx;
  };
  // Counting sort of the grains 0 .. count-1 (current internal order) into cells: cell_of,
  // cell_start (CSR offsets per cell) and fill (each cell's next free slot).
  auto count_into_cells = [&](std::size_t count) {
    cell_start.assign(ncell + 1, 0);
    cell_of.resize(n);
    for (std::size_t q = 0; q < count; ++q) {
      cell_of[q] = cell_index(q);
      ++cell_start[static_cast<std::size_t>(cell_of[q]) + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
    fill.assign(cell_start.begin(), cell_start.end() - 1);
  };

  // 1. New order of the free grains: by cell, ties by State index (a function of the positions
  // only, not of the previous order). Brute-force boxes: State order.
  {
    order.resize(n);
    tmpi.resize(n);  // internal index of each State index
    for (std::size_t q = 0; q < n; ++q) tmpi[static_cast<std::size_t>(ext[q])] = static_cast<std::int32_t>(q);
    if (G.brute) {
      for (std::size_t e = 0; e < n; ++e) order[e] = tmpi[e];
    } else {
      count_into_cells(nf);
      for (std::size_t e = 0; e < nf; ++e) {  // State indices of free grains are 0 .. nf-1
        const std::int32_t q = tmpi[e];
        order[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[static_cast<std::size_t>(q)])]++)] = q;
      }
      for (std::size_t e = nf; e < n; ++e) order[e] = tmpi[e];
    }
    permute(order);
  }

  // Positions and radii side by side (the candidate test reads nothing else).
  pos.resize(n);
  for (std::size_t i = 0; i < n; ++i) pos[i] = {X(i), Z(i), g[i].r, 0.0};
  pair_start.assign(nf + 1, 0);
  if (G.brute) return;
  // Cell lists of all grains in the new order: in each cell its free grains (consecutive
  // numbers, since they were just sorted by cell), then its wall grains (numbers >= nf).
  count_into_cells(n);
  cell_items.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    cell_items[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] =
        static_cast<std::int32_t>(i);
  cell_walls.resize(ncell);  // where each cell's wall grains begin in cell_items
  for (std::size_t c = 0; c < ncell; ++c) {
    std::int32_t a = cell_start[c];
    while (a < cell_start[c + 1] && static_cast<std::size_t>(cell_items[static_cast<std::size_t>(a)]) < nf) ++a;
    cell_walls[c] = a;
  }
}

// Rebuild, part 2: the pairs of free grains [nf t/nt, nf (t+1)/nt) (nt = pair_parts) into
// buffer t, and pair_start of those grains relative to it. Threads may run their parts at once
// (each writes only its own buffer and grains); the list is the same for any nt.
void System::Impl::rebuild_pairs(int t) {
  const int nt = pair_parts;
  const Grid& G = grid;
  const bool periodic_z = G.periodic_z;
  const int ncx = G.ncx, ncz = G.ncz;
  const double Lx = state.Lx, Lz = state.Lz;
  const double hLx = 0.5 * Lx, hLz = 0.5 * Lz;
  std::size_t i0 = 0, i1 = 0;
  detail::ThreadTeam::share(nf, t, nt, i0, i1);
  PairBuf& B = pair_buf[static_cast<std::size_t>(t)];
  std::size_t m = 0;  // pairs found so far
  // Candidates are written unconditionally and kept by advancing m (no branch on the distance
  // test, which goes either way for about half of them); the buffer is first made long enough.
  auto room = [&](std::size_t more) {
    if (B.pj.size() < m + more) {
      B.pj.resize((m + more) * 3 / 2 + 64);
      B.geo.resize(B.pj.size());
    }
  };
  auto consider = [&](std::size_t i, std::size_t j) __attribute__((always_inline)) {
    double dx = pos[i].x - pos[j].x, dz = pos[i].z - pos[j].z;
    double shx = 0, shz = 0;
    if (dx > hLx) shx = -Lx;
    else if (dx < -hLx) shx = Lx;
    if (periodic_z) {
      if (dz > hLz) shz = -Lz;
      else if (dz < -hLz) shz = Lz;
    }
    dx += shx;
    dz += shz;
    const double rc = pos[i].r + pos[j].r + kSkin;
    const double mi = mass[i], mj = mass[j];
    const double m_ij = (j < nf) ? mi * mj / (mi + mj) : mi;
    B.pj[m] = static_cast<std::int32_t>(j);
    B.geo[m] = {shx, shz, 2.0 * zeta * std::sqrt(m_ij * (2.0 * kt)), 0.0};
    m += (dx * dx + dz * dz < rc * rc) ? 1 : 0;
  };
  // Pairs of grain i (from its first pair to the end) sorted by j.
  auto sort_tail = [&](std::size_t first) {
    for (std::size_t a = first + 1; a < m; ++a)
      for (std::size_t b = a; b > first && B.pj[b - 1] > B.pj[b]; --b) {
        std::swap(B.pj[b - 1], B.pj[b]);
        std::swap(B.geo[b - 1], B.geo[b]);
      }
  };
  if (G.brute) {
    for (std::size_t i = i0; i < i1; ++i) {
      pair_start[i] = static_cast<std::int32_t>(m);
      room(n - i);
      for (std::size_t j = i + 1; j < n; ++j) consider(i, j);
    }
  } else {
    // Partners j > i of free grain i in cell c: in c, the grains after i; in a neighbour cell
    // numbered above c, all of them (its free grains come later in the sorted order); in one
    // numbered below c, only its wall grains. No test of j > i per candidate.
    for (std::size_t i = i0; i < i1; ++i) {
      const std::size_t first = m;
      pair_start[i] = static_cast<std::int32_t>(first);
      const int ci = cell_of[i];
      const int cx = ci % ncx, cz = ci / ncx;
      std::int32_t from[9], to[9];
      int nc = 0;
      std::size_t cand = 0;
      for (int oz = -1; oz <= 1; ++oz) {
        int qz = cz + oz;  // (no % here: an integer division per cell was a tenth of the search)
        if (qz < 0 || qz >= ncz) {
          if (!periodic_z) continue;
          qz += qz < 0 ? ncz : -ncz;
        }
        for (int ox = -1; ox <= 1; ++ox) {
          int qx = cx + ox;
          if (qx < 0) qx += ncx;
          else if (qx >= ncx) qx -= ncx;
          const int c = qz * ncx + qx;
          const std::size_t cu = static_cast<std::size_t>(c);
          std::int32_t a0 = cell_walls[cu];
          if (c > ci) a0 = cell_start[cu];
          else if (c == ci) a0 = static_cast<std::int32_t>(i) - cell_items[static_cast<std::size_t>(cell_start[cu])] + cell_start[cu] + 1;
          from[nc] = a0;
          to[nc] = cell_start[cu + 1];
          cand += static_cast<std::size_t>(std::max(0, to[nc] - a0));
          ++nc;
        }
      }
      room(cand);
      for (int q = 0; q < nc; ++q)
        for (std::int32_t a = from[q]; a < to[q]; ++a)
          consider(i, static_cast<std::size_t>(cell_items[static_cast<std::size_t>(a)]));
      sort_tail(first);
    }
  }
  B.count = m;
}

// Rebuild, part 3: the thread buffers joined into the list, springs carried over (as indexed by
// index_history), the gather's tables and the thread shares. In stages separated by sync(), run
// by each of the pair_parts threads t (each mostly on the pairs it found), or by one with
// pair_parts = 1 and a sync that does nothing; the arrays are the same for any pair_parts.
void System::Impl::rebuild_finish(int t, bool geometry_from_ref, const std::function<void()>& sync) {
  const int parts = pair_parts;
  const std::size_t tu = static_cast<std::size_t>(t);
  constexpr std::size_t C = detail::kChunk;
  const std::size_t nchunk = (nf + C - 1) / C;
  constexpr std::int32_t rec = sizeof(detail::PairForce), half = rec / 2;
  // 1. (thread 0) Where each buffer goes; the per-pair arrays sized (every element is written
  // below).
  if (t == 0) {
    std::size_t np = 0;
    for (int u = 0; u < parts; ++u) {
      PairBuf& B = pair_buf[static_cast<std::size_t>(u)];
      B.base = np;
      np += B.count;
    }
    pair_start[nf] = static_cast<std::int32_t>(np);
    for (auto* v : {&pj, &pi_off, &pj_off, &pi_ext, &pj_ext, &inc}) v->resize(np);
    for (auto* v : {&sx, &sz, &damp, &xi}) v->resize(np);
    // One more pair force than pairs: the zero that pads the gather's table. The others are all
    // written by the pair loop before they are read. Grown with headroom: the list length
    // changes at every rebuild, and a fresh allocation of this size (a cache line per pair) is
    // new pages from the system, which cost more than the rest of the rebuild.
    if (pf.capacity() < np + 1) pf.reserve((np + 1) * 5 / 4);
    pf.resize(np + 1);
    pf[np] = detail::PairForce{};
  }
  sync();
  const std::size_t np = pj.size();
  // 2. (each thread, its buffer) The pairs into place: grains, shifts, dashpots, State indices,
  // the pair loop's byte offsets, the springs carried over; pairs per second grain counted.
  PairBuf& B = pair_buf[tu];
  {
    std::size_t i0 = 0, i1 = 0;
    detail::ThreadTeam::share(nf, t, parts, i0, i1);
    const std::size_t base = B.base, end = base + B.count;
    B.inc_at.assign(n, 0);
    for (std::size_t k = base; k < end; ++k) {
      const std::int32_t j = B.pj[k - base];
      const PairGeo& q = B.geo[k - base];
      pj[k] = j;
      sx[k] = q.sx;
      sz[k] = q.sz;
      damp[k] = q.damp;
      pj_ext[k] = ext[static_cast<std::size_t>(j)];
      pj_off[k] = j * static_cast<std::int32_t>(sizeof(Body));
      ++B.inc_at[static_cast<std::size_t>(j)];
    }
    for (std::size_t i = i0; i < i1; ++i) pair_start[i] += static_cast<std::int32_t>(base);
    for (std::size_t i = i0; i < i1; ++i) {
      const std::size_t k1 = i + 1 < i1 ? static_cast<std::size_t>(pair_start[i + 1]) : end;
      for (std::size_t k = static_cast<std::size_t>(pair_start[i]); k < k1; ++k) {
        pi_ext[k] = ext[i];
        pi_off[k] = static_cast<std::int32_t>(i * sizeof(Body));
        double x = 0.0;
        if (!hist_off.empty()) {
          const std::int32_t a = std::min(pi_ext[k], pj_ext[k]), b = std::max(pi_ext[k], pj_ext[k]);
          for (std::int32_t u = hist_off[static_cast<std::size_t>(a)]; u < hist_off[static_cast<std::size_t>(a) + 1]; ++u)
            if (hist_keys[static_cast<std::size_t>(u)].b == b) {
              x = hist_keys[static_cast<std::size_t>(u)].xi;
              break;
            }
        }
        xi[k] = x;
      }
    }
  }
  sync();
  // 3. (thread 0) Pairs by second grain, in pair order within a j (thread u's pairs of a j after
  // those of threads < u): inc_off, and where each thread's go. The gather's table: per chunk of
  // kChunk free grains, rows of one entry per grain (own pairs: the first half of their records,
  // then pairs as second grain: the second half), as many rows as the chunk's longest list.
  if (t == 0) {
    inc_off.assign(n + 1, 0);
    for (std::size_t j = 0; j < n; ++j) {
      std::int32_t at = inc_off[j];
      for (int u = 0; u < parts; ++u) {
        std::int32_t& c = pair_buf[static_cast<std::size_t>(u)].inc_at[j];
        const std::int32_t cnt = c;
        c = at;
        at += cnt;
      }
      inc_off[j + 1] = at;
    }
    auto count = [&](std::size_t p) {
      return p < nf ? (pair_start[p + 1] - pair_start[p]) + (inc_off[p + 1] - inc_off[p]) : 0;
    };
    chunk_at.assign(nchunk + 1, 0);
    for (std::size_t c = 0; c < nchunk; ++c) {
      std::int32_t rows = 0;
      for (std::size_t l = 0; l < C; ++l) rows = std::max(rows, count(c * C + l));
      chunk_at[c + 1] = chunk_at[c] + rows * static_cast<std::int32_t>(C);
    }
    entry.resize(static_cast<std::size_t>(chunk_at[nchunk]));
    sums.resize(nchunk * C);
  }
  sync();
  // 4. (each thread) Its pairs into inc; positions of the list build.
  {
    const std::size_t base = B.base, end = base + B.count;
    for (std::size_t k = base; k < end; ++k)
      inc[static_cast<std::size_t>(B.inc_at[static_cast<std::size_t>(pj[k])]++)] = static_cast<std::int32_t>(k);
    std::size_t q0 = 0, q1 = 0;
    detail::ThreadTeam::share(n, t, parts, q0, q1);
    if (!geometry_from_ref)
      for (std::size_t q = q0; q < q1; ++q) ref[q] = {g[q].x, g[q].z};
  }
  sync();
  // 5. (each thread, a share of the chunks) The gather's table (cells past a grain's list:
  // the zero record) and zero sums.
  {
    std::size_t c0 = 0, c1 = 0;
    detail::ThreadTeam::share(nchunk, t, parts, c0, c1);
    std::fill(entry.begin() + chunk_at[c0], entry.begin() + chunk_at[c1], static_cast<std::int32_t>(np) * rec);
    std::fill(sums.begin() + static_cast<std::ptrdiff_t>(c0 * C), sums.begin() + static_cast<std::ptrdiff_t>(c1 * C),
              detail::ForceSum{});
    for (std::size_t p = c0 * C; p < std::min(nf, c1 * C); ++p) {
      std::size_t cell = static_cast<std::size_t>(chunk_at[p / C]) + p % C;
      for (std::int32_t k = pair_start[p]; k < pair_start[p + 1]; ++k, cell += C) entry[cell] = k * rec;
      for (std::int32_t a = inc_off[p]; a < inc_off[p + 1]; ++a, cell += C)
        entry[cell] = inc[static_cast<std::size_t>(a)] * rec + half;
    }
  }
  if (t != 0) return;

  // 6. (thread 0) Thread shares of each phase of a step: pair forces (per grain: its pairs as first grain,
  // and its forcing term), and the end of the step (the gather's entries, and the grain's
  // updates; thread 0 also gathers and moves the walls, whose gather is scalar).
  auto pairs_of = [&](std::size_t i) { return static_cast<double>(pair_start[i + 1] - pair_start[i]); };
  auto incoming = [&](std::size_t i) { return static_cast<double>(inc_off[i + 1] - inc_off[i]); };
  double walls = 0;
  for (std::size_t i = nf; i < n; ++i) walls += 6.0 + 2.0 * incoming(i);
  balance(pair_share, [&](std::size_t i) { return 1.0 + pairs_of(i); }, 0.0, 1);
  balance(end_share, [&](std::size_t i) { return 4.0 + pairs_of(i) + incoming(i); }, walls,
          detail::kChunk);
}

// Thread shares of one phase: equal work by the model cost(i) of free grain i (plus cost_thread0
// for thread 0), corrected by each thread's measured rate: a core that did its model cost in
// less time since the last rebuild gets more (another job on the other core, or a model that is
// off, would otherwise leave one thread waiting at every barrier). Cut at multiples of `grain`
// (the end phase: kChunk grains, the gather's chunks; threads then rarely write into one cache
// line) or at nf. Results do not depend on the shares.
template <class Cost>
void System::Impl::balance(Shares& S, Cost cost, double cost_thread0, std::size_t grain) {
  const int nt = team.size();
  S.split.assign(static_cast<std::size_t>(nt) + 1, nf);
  S.split[0] = 0;
  if (nt == 1) return;
  const std::size_t ntu = static_cast<std::size_t>(nt);
  bool measured = true;
  for (std::size_t t = 0; t < ntu; ++t) measured = measured && S.busy[t].v > 0 && S.cost[t] > 0;
  if (measured) {
    double mean = 0;
    for (std::size_t t = 0; t < ntu; ++t) mean += S.cost[t] / S.busy[t].v / nt;
    for (std::size_t t = 0; t < ntu; ++t) {
      // Smoothed, and kept within a factor 4 of the mean (a thread descheduled for a while
      // must not lose all its work).
      const double r = std::clamp(S.cost[t] / S.busy[t].v / mean, 0.25, 4.0);
      S.rate[t] = 0.5 * S.rate[t] + 0.5 * r;
    }
  }
  for (auto& b : S.busy) b.v = 0;
  std::vector<double> target(ntu + 1, 0.0);  // cumulative fractions of the total cost
  for (std::size_t t = 0; t < ntu; ++t) target[t + 1] = target[t] + S.rate[t];
  for (auto& v : target) v /= target[ntu];
  double total = cost_thread0;
  for (std::size_t i = 0; i < nf; ++i) total += cost(i);
  double acc = cost_thread0;
  std::size_t t = 1;
  for (std::size_t i = 0; i < nf && t < ntu; ++i) {
    acc += cost(i);
    while (t < ntu && acc >= total * target[t]) {
      S.split[t] = std::min(nf, (i + 1 + grain - 1) / grain * grain);
      ++t;
    }
  }
  for (std::size_t u = 1; u <= ntu; ++u) S.split[u] = std::max(S.split[u], S.split[u - 1]);
  for (std::size_t u = 0; u < ntu; ++u) {
    double c = u == 0 ? cost_thread0 : 0.0;
    for (std::size_t i = S.split[u]; i < S.split[u + 1]; ++i) c += cost(i);
    S.cost[u] = c;
  }
}


namespace {

// Everything the step loop reads, gathered once so that the loop works on raw pointers.
struct Kernel {
  Body* g; Vec2* f; double* tq;
  const double* mass;
  const Vec2* ref;
  const std::int32_t *pair_start, *inc_off, *inc;
  double* bf;
  const double *efx, *efz, *etq;
  std::size_t nf;
  const detail::KernelSet* isa;  // the W-lane loops
  // The pair loop this contact law needs (frictionless, friction, friction with tangential
  // dashpot), chosen once per kernel() so the loop itself has no branch on it.
  void (*pairs)(const detail::PairArgs&, std::size_t, std::size_t);
  detail::PairArgs pa;           // their pair arrays and contact constants
  double grav, z_c;             // buffer forcing
  detail::GatherArgs ga;
};

// (x, z) pairs as one SSE2 register where available; each lane does exactly the scalar
// operations, so results do not depend on it.
#if defined(__SSE2__)
struct V2 { __m128d v; };
inline V2 ld(const double* p) { return {_mm_loadu_pd(p)}; }
inline void st(double* p, V2 a) { _mm_storeu_pd(p, a.v); }
inline V2 operator+(V2 a, V2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline V2 operator-(V2 a, V2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline V2 operator*(V2 a, V2 b) { return {_mm_mul_pd(a.v, b.v)}; }
inline V2 splat(double a) { return {_mm_set1_pd(a)}; }
inline V2 make(double x, double z) { return {_mm_set_pd(z, x)}; }
inline double lo(V2 a) { return _mm_cvtsd_f64(a.v); }
inline double hi(V2 a) { return _mm_cvtsd_f64(_mm_unpackhi_pd(a.v, a.v)); }
#else
struct V2 { double x, z; };
inline V2 ld(const double* p) { return {p[0], p[1]}; }
inline void st(double* p, V2 a) { p[0] = a.x; p[1] = a.z; }
inline V2 operator+(V2 a, V2 b) { return {a.x + b.x, a.z + b.z}; }
inline V2 operator-(V2 a, V2 b) { return {a.x - b.x, a.z - b.z}; }
inline V2 operator*(V2 a, V2 b) { return {a.x * b.x, a.z * b.z}; }
inline V2 splat(double a) { return {a, a}; }
inline V2 make(double x, double z) { return {x, z}; }
inline double lo(V2 a) { return a.x; }
inline double hi(V2 a) { return a.z; }
#endif

// Contact forces of the pairs of grains [b, e) (pairs are grouped by their first grain i), by
// the W-lane loop of kernel.hpp: each pair's force on i, F_t and spring are written in pair
// order (zeros for pairs that do not touch: no branch per pair, so no misprediction on the
// ~65 % of listed pairs that do not touch). Grain forces are summed afterwards by gather, each
// grain's in a fixed order, so no two threads ever add to the same grain and the sums do not
// depend on the thread count.
void pair_forces(const Kernel& K, std::size_t b, std::size_t e) {
  const std::size_t k0 = static_cast<std::size_t>(K.pair_start[b]);
  const std::size_t k1 = static_cast<std::size_t>(K.pair_start[e]);
  K.pairs(K.pa, k0, k1);
}

// The contact force on wall grain p: minus the pair forces where it is the second grain (walls
// are never first), in pair order; the summed tangential forces become the torque -r sum F_t.
template <bool Friction>
inline void gather_wall(const Kernel& K, std::size_t p, double& fx, double& fz, double& tq) {
  V2 F = splat(0.0);
  double t = 0;
  const detail::PairForce* __restrict PF = K.pa.out;
  const std::int32_t* __restrict INC = K.inc;
  const std::int32_t a1 = K.inc_off[p + 1];
  for (std::int32_t a = K.inc_off[p]; a < a1; ++a) {
    const detail::PairForce& o = PF[INC[a]];
    F = F - ld(&o.fx);
    if constexpr (Friction) t += o.ft;
  }
  fx = lo(F);
  fz = hi(F);
  tq = Friction ? -K.g[p].r * t : 0.0;
}

// The pair-force sums (kernel.hpp ForceSum) of free grains [b, e): the W-lane gather; b is a
// multiple of kChunk, e one or nf.
inline void gather_sums(const Kernel& K, std::size_t b, std::size_t e) {
  constexpr std::size_t C = detail::kChunk;
  K.isa->gather(K.ga, b / C, (e + C - 1) / C);
}

// The buffer forcing on grain p: m g [-exp(-(z - z_c)^2/2) + exp(-(z + z_c)^2/2)]. Scalar, with
// libm's exp: a vectorised exp of our own (1 ulp) was measured, but it changes forcing-on
// trajectories at round-off, and the chaotic divergence that follows moves the short default
// campaign's calibrated mu_c (0.2585 -> 0.3085, within its fit error of 0.054) out of the slow
// test's 10 % band; with libm's exp, trajectories are those of the scalar kernel bit for bit.
inline double forcing_term(const Kernel& K, std::size_t p) {
  const double zp = K.g[p].z;
  const double d1 = zp - K.z_c, d2 = zp + K.z_c;
  double fs = 0;
  if (std::fabs(d1) < kForcingRange) fs -= std::exp(-0.5 * d1 * d1);
  if (std::fabs(d2) < kForcingRange) fs += std::exp(-0.5 * d2 * d2);
  return K.mass[p] * K.grav * fs;
}

// The forcing terms of grains [b, e) into bf, in a loop of their own: a call to exp inside the
// end-of-step pass would make it save and restore its vector registers around every call.
inline void forcing_terms(const Kernel& K, std::size_t b, std::size_t e) {
  for (std::size_t p = b; p < e; ++p) K.bf[p] = forcing_term(K, p);
}

// Body forces on grain p (the forcing term from bf, filled by forcing_terms).
template <bool Forcing, bool External>
inline void body_force_one(const Kernel& K, std::size_t p, double& fx, double& fz, double& tq) {
  if constexpr (Forcing) fz += K.bf[p];
  if constexpr (External) {
    fx += K.efx[p];
    fz += K.efz[p];
    tq += K.etq[p];
  }
}

// End of a step for free grains [b, e): gather of the pair forces (as gather_one), body forces,
// second half kick; with Next, also the first half kick of the next step and its drift,
// returning the largest squared displacement since the last list build.
template <bool Friction, bool Forcing, bool External, bool Next>
double end_step(const Kernel& K, std::size_t b, std::size_t e, double hdt, double dt) {
  const V2 H = splat(hdt), D = splat(dt);
  // Local restrict copies: stores through them cannot change the Kernel's pointers.
  gather_sums(K, b, e);
  const detail::ForceSum* __restrict S = K.ga.sum;
  Body* __restrict G = K.g;
  Vec2* __restrict FF = K.f;
  double* __restrict TQ = K.tq;
  const Vec2* __restrict REF = K.ref;
  double md = 0;
  for (std::size_t p = b; p < e; ++p) {
    Body& g = G[p];
    V2 F = ld(&S[p].fx);
    const double t = Friction ? S[p].ft : 0.0;
    double tqp = Friction ? -g.r * t : 0.0;
    if constexpr (Forcing || External) {
      double fx = lo(F), fz = hi(F);
      body_force_one<Forcing, External>(K, p, fx, fz, tqp);
      F = make(fx, fz);
    }
    st(&FF[p].x, F);
    TQ[p] = tqp;
    const V2 A = (F * splat(g.inv_m)) * H;
    V2 V = ld(&g.vx) + A;
    const double aw = tqp * g.inv_I * hdt;
    double w = g.w + aw;
    if constexpr (Next) {
      V = V + A;
      w += aw;
      const V2 P = ld(&g.x) + V * D;
      st(&g.x, P);
      const V2 E = P - ld(&REF[p].x);
      const V2 E2 = E * E;
      md = std::max(md, lo(E2) + hi(E2));
    }
    st(&g.vx, V);
    g.w = w;
  }
  return md;
}

// First half kick and drift of free grains [b, e) from the stored forces; returns the largest
// squared displacement since the last list build.
inline double kick_drift(const Kernel& K, std::size_t b, std::size_t e, double hdt, double dt) {
  double md = 0;
  for (std::size_t p = b; p < e; ++p) {
    Body& g = K.g[p];
    const double im = g.inv_m;
    g.vx += K.f[p].x * im * hdt;
    g.vz += K.f[p].z * im * hdt;
    g.w += K.tq[p] * g.inv_I * hdt;
    g.x += g.vx * dt;
    g.z += g.vz * dt;
    const double ex = g.x - K.ref[p].x, ez = g.z - K.ref[p].z;
    md = std::max(md, ex * ex + ez * ez);
  }
  return md;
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
    K.g = I->g.data(); K.f = I->f.data(); K.tq = I->tq.data();
    K.mass = I->mass.data();
    K.ref = I->ref.data();
    K.pair_start = I->pair_start.data(); K.inc_off = I->inc_off.data(); K.inc = I->inc.data();
    K.bf = I->bf.data();
    K.efx = I->efx.data(); K.efz = I->efz.data(); K.etq = I->etq.data();
    K.nf = I->nf;
    K.isa = &detail::active_kernels();
    K.pa = {I->g.data(), I->pi_off.data(), I->pj_off.data(), I->sx.data(), I->sz.data(),
            I->damp.data(), I->xi.data(), I->pf.data(),
            c.kn, I->kt, c.mu_p, dt, c.damp_t};
    K.pairs = c.mu_p == 0  ? K.isa->pairs_frictionless
              : c.damp_t > 0 ? K.isa->pairs_friction_damped
                             : K.isa->pairs_friction;
    K.grav = d.g;
    K.z_c = d.z_c;
    K.ga = {I->pf.data(), I->entry.data(), I->chunk_at.data(), I->sums.data()};
    return K;
  }

  // Wraps positions into the box, re-sorts the grains and rebuilds the neighbour list, the
  // pair search shared by the team (rare: every few hundred steps). Called by all threads.
  void rebuild_now(int tid) {
    auto& team = I->team;
    const bool pz = d.mode == WallMode::kNone;
    // The springs to carry over are read from the old list by thread 1 while thread 0 sorts.
    if (tid == (team.size() > 1 ? 1 : 0)) {
      I->carried.clear();
      if (c.mu_p > 0) I->carried = I->current_history();
      I->index_history(I->carried);
    }
    if (tid == 0) {
      I->wrap(pz);
      I->rebuild_sort(false, pz, team.size());
    }
    team.barrier(tid);
    I->rebuild_pairs(tid);
    team.barrier(tid);
    I->rebuild_finish(tid, false, [&] { team.barrier(tid); });
    team.barrier(tid);
  }

  // Wall kick by half a step from the current wall forces (serial).
  template <WallMode M>
  void wall_kick(bool end_of_step) {
    if constexpr (M == WallMode::kNone) return;
    else {
      const double hdt = 0.5 * dt;
      const std::size_t n = I->n, nf = I->nf, nb = I->nb;
      const Vec2* f = I->f.data();
      double top_fz = 0;
      for (std::size_t p = nf + nb; p < n; ++p) top_fz += f[p].z;
      if (d.both_walls_normal) {
        // The walls move as z_top = -z_bottom: one degree of freedom, the half gap, driven by
        // the difference of the grains' pushes and the two loads P_w L_x.
        double bottom_fz = 0;
        for (std::size_t p = nf; p < nf + nb; ++p) bottom_fz += f[p].z;
        s->top_vz += (top_fz - bottom_fz - 2.0 * d.P_w * s->Lx) / (I->M_top + I->M_bottom) * hdt;
      } else {
        s->top_vz += (top_fz - d.P_w * s->Lx) / I->M_top * hdt;
      }
      if (end_of_step) {
        s->sum_top_fz += top_fz;
        ++s->sum_steps;
      }
      if constexpr (M == WallMode::kStress) {
        double bfx = 0, tfx = 0;
        for (std::size_t p = nf; p < nf + nb; ++p) bfx += f[p].x;
        for (std::size_t p = nf + nb; p < n; ++p) tfx += f[p].x;
        s->bottom_vx += (bfx - d.tau * s->Lx) / I->M_bottom * hdt;
        s->top_vx += (tfx + d.tau * s->Lx) / I->M_top * hdt;
        if (end_of_step) {
          s->sum_top_fx += tfx;
          s->sum_bottom_fx += bfx;
        }
      }
    }
  }

  // Walls: first half kick and drift (thread 0); returns their largest squared displacement.
  template <WallMode M>
  double walls_start(const Kernel& K) {
    if constexpr (M == WallMode::kNone) return 0.0;
    else {
      const std::size_t n = I->n, nf = I->nf;
      wall_kick<M>(false);
      s->top_dz += s->top_vz * dt;
      const double bvx = s->bottom_vx, tvx = s->top_vx, tvz = s->top_vz;
      const double bvz = d.both_walls_normal ? -tvz : 0.0;
      const std::size_t top0 = nf + I->nb;
      double md = 0;
      for (std::size_t p = nf; p < n; ++p) {
        Body& b = K.g[p];
        const bool top = p >= top0;
        b.vx = top ? tvx : bvx;
        b.vz = top ? tvz : bvz;
        b.x += b.vx * dt;
        b.z += b.vz * dt;
        const double ex = b.x - K.ref[p].x, ez = b.z - K.ref[p].z;
        md = std::max(md, ex * ex + ez * ez);
      }
      return md;
    }
  }

  template <bool Friction, bool Forcing, bool External, WallMode M>
  std::uint64_t run(std::uint64_t nsteps, const volatile int* stop) {
    auto& team = I->team;
    const int nt = team.size();
    const std::size_t n = I->n;
    const std::size_t nf = I->nf;
    const double half_skin2 = 0.25 * kSkin * kSkin;
    std::uint64_t done = 0;
    if (nsteps == 0) return 0;

    // Two meeting points per step: after the drift (all positions known) and after the pair
    // forces (all pair forces known). Everything else touches only a thread's own grains; thread
    // 0 owns the walls and the wall bookkeeping, so no other barrier is needed. The end of a step
    // (gather, second kick) and the start of the next (first kick, drift) run in one pass over a
    // thread's grains, with the same operations in the same order as two passes.
    bool stop_requested = false;
    std::function<void(int)> body = [&](int tid) {
      const std::size_t tix = static_cast<std::size_t>(tid);
      Kernel K = kernel();
      // Own grains in the pair phase [pb, pe) and in the end phase [eb, ee).
      std::size_t pb = 0, pe = 0, eb = 0, ee = 0;
      auto own = [&] {
        pb = I->pair_share.split[tix];
        pe = I->pair_share.split[tix + 1];
        eb = I->end_share.split[tix];
        ee = I->end_share.split[tix + 1];
      };
      own();
      const double hdt = 0.5 * dt;
      double md = kick_drift(K, eb, ee, hdt, dt);
      if (tid == 0) md = std::max(md, walls_start<M>(K));
      // Each thread's time at work (not waiting) in each phase: between list rebuilds, by which
      // the next rebuild balances the shares with several threads (results never depend on
      // them), and in total for phase_times(). Four clock reads per step; 28 ns each on the
      // development VM, about 0.5 % of a 23 us step.
      using Clock = std::chrono::steady_clock;
      Clock::duration busy_pairs{}, busy_end{};
      Clock::duration sum_pairs{}, sum_end{}, sum_rebuild{};
      const auto loop_start = Clock::now();
      for (std::uint64_t k = 0;; ++k) {
        I->max_disp2[tix].v = md;
        team.barrier(tid);
        // Every thread reaches the same decisions from the same numbers.
        double mx = 0;
        for (int t = 0; t < nt; ++t) mx = std::max(mx, I->max_disp2[static_cast<std::size_t>(t)].v);
        if (mx > half_skin2) {
          const auto r0 = Clock::now();
          rebuild_now(tid);
          sum_rebuild += Clock::now() - r0;
          busy_pairs = busy_end = Clock::duration{};
          K = kernel();
          own();
        }
        // Pair forces of own grains (as first grain of a pair).
        const auto t0 = Clock::now();
        pair_forces(K, pb, pe);
        if constexpr (Forcing) forcing_terms(K, pb, pe);
        if (tid == 0) stop_requested = stop != nullptr && *stop != 0;
        const auto t1 = Clock::now();
        team.barrier(tid);
        const bool last = stop_requested || k + 1 == nsteps;
        // Gather, body forces and second kick of own grains; unless this was the last step,
        // also the first kick and drift of the next step.
        const auto t2 = Clock::now();
        md = last ? end_step<Friction, Forcing, External, false>(K, eb, ee, hdt, dt)
                  : end_step<Friction, Forcing, External, true>(K, eb, ee, hdt, dt);
        if (tid == 0) {
          if constexpr (M != WallMode::kNone) {
            for (std::size_t p = nf; p < n; ++p) {
              double gx, gz, gt;
              gather_wall<Friction>(K, p, gx, gz, gt);
              K.f[p] = Vec2{gx, gz};
              K.tq[p] = gt;
            }
            wall_kick<M>(true);
          }
          ++done;
          ++s->step;
          if (!last) md = std::max(md, walls_start<M>(K));
        }
        const auto t3 = Clock::now();
        sum_pairs += t1 - t0;
        sum_end += t3 - t2;
        busy_pairs += t1 - t0;
        busy_end += t3 - t2;
        I->pair_share.busy[tix].v = std::chrono::duration<double>(busy_pairs).count();
        I->end_share.busy[tix].v = std::chrono::duration<double>(busy_end).count();
        if (last) break;
      }
      using Sec = std::chrono::duration<double>;
      System::PhaseTimes& pt = I->phase[tix].t;
      pt.pairs += Sec(sum_pairs).count();
      pt.end += Sec(sum_end).count();
      pt.rebuild += Sec(sum_rebuild).count();
      pt.total += Sec(Clock::now() - loop_start).count();
    };
    team.run(body);
    return done;
  }
};

}  // namespace

void System::invalidate_forces() {
  auto& I = *impl_;
  // The caller may have edited the State: read it again (springs: those of the current list).
  const std::vector<State::History> h = I.current_history();
  I.import_state();
  const bool pz = drive_.mode == WallMode::kNone;
  I.wrap(pz);
  const std::vector<State::History> none;
  I.rebuild(false, pz, contact_.mu_p > 0 ? h : none);
  Stepper st{&I, &state_, contact_, drive_, dt_};
  Kernel K = st.kernel();
  const std::size_t n = I.n, nf = I.nf;
  // Initial forces with zero increment of the tangential springs.
  Kernel K0 = K;
  K0.pa.dt = 0;
  pair_forces(K0, 0, nf);
  const bool forcing = drive_.mode != WallMode::kNone && drive_.g != 0;
  if (forcing) forcing_terms(K, 0, nf);
  gather_sums(K, 0, nf);
  for (std::size_t p = 0; p < n; ++p) {
    double gx, gz, gt;
    if (p < nf) {
      gx = I.sums[p].fx;
      gz = I.sums[p].fz;
      gt = contact_.mu_p > 0 ? -I.g[p].r * I.sums[p].ft : 0.0;
    } else if (contact_.mu_p > 0) {
      gather_wall<true>(K, p, gx, gz, gt);
    } else {
      gather_wall<false>(K, p, gx, gz, gt);
    }
    if (p < nf) {
      if (forcing && I.has_external) body_force_one<true, true>(K, p, gx, gz, gt);
      else if (forcing) body_force_one<true, false>(K, p, gx, gz, gt);
      else if (I.has_external) body_force_one<false, true>(K, p, gx, gz, gt);
    }
    K.f[p] = Vec2{gx, gz};
    K.tq[p] = gt;
  }
  state_.forces_valid = true;
  I.export_state();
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
  // The State in the caller's order, with the springs of current contacts (checkpoints).
  I.export_state();
  return done;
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
  return {I.pi_ext.data(), I.pj_ext.data(), I.view_sx.data(), I.view_sz.data(),
          I.view_fx.data(), I.view_fz.data(), np};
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
      if (ov > 0)
        E += 0.5 * contact_.kn * ov * ov +
             (friction ? 0.5 * I.kt * I.xi[k] * I.xi[k] : 0.0);
    }
  return E;
}

}  // namespace nlrheo::dem
