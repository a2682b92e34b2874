#pragma once
// What System (nlrheo/dem/system.hpp) keeps behind its opaque Impl: the grains in the kernel's
// internal order, the neighbour list and the gather's tables, the thread team and its shares.
// Which file does what with it:
//   system.cpp          construction (input checks, dt), queries, energies, the pair view
//   state_transfer.cpp  State (caller's order) <-> internal arrays; springs as State history
//   neighbour_list.cpp  the cell sort and the pair list, built in parts a team can share
//   thread_shares.cpp   each phase's split of the free grains among threads
//   step_loop.cpp       initial forces and the stepping loop (its inner pieces: step_kernel.hpp)
//
// Layout. The kernel works on its own copy of the grains, in an internal order: free grains
// sorted by neighbour-list cell (rows of cells in z, x within a row) at every list rebuild, so
// that the neighbours of a grain are a few hundred bytes away and each thread's grains form a
// compact slab; wall grains keep their places after the free grains. What the pair loop reads of
// a grain (position, velocity, spin, radius; and its inverse mass and inertia) is one 64-byte
// record (kernel.hpp), loaded whole and transposed by the W-lane pair loop; what it reads of a
// pair (indices, shift, damping, spring) are arrays in pair order, W pairs per vector load, and
// it writes one force record per pair. The integration works on (x, z) pairs with SSE2. State
// keeps the caller's order: it is read at construction and by invalidate_forces(), and written
// back at the end of advance(). The order is a function of the positions at the last rebuild
// only (State::x_ref, z_ref; ties in a cell by grain number), so a run restored from a
// checkpoint finds the same order, pair list and summation order.
#include <algorithm>
#include <cstdint>
#include <functional>
#include <vector>

#include "kernel.hpp"
#include "nlrheo/dem/system.hpp"
#include "thread_shares.hpp"
#include "thread_team.hpp"

namespace nlrheo::dem {

namespace detail {
// Neighbour-list skin [d]. 0.2 d was measured ~6 % faster than 0.3 d on the paper's cell (fewer
// listed pairs that do not touch); the list is then rebuilt every ~600 steps at U_w = 0.5.
constexpr double kSkin = 0.2;
struct Vec2 {
  double x, z;
};
struct PairGeo {
  double sx, sz, damp, xi;
};  // a pair while the list is built
}  // namespace detail

struct System::Impl {
  using Body = detail::Body;
  using Vec2 = detail::Vec2;
  using PairGeo = detail::PairGeo;
  using Shares = detail::Shares;
  using Slot = detail::Slot;

  State state;
  detail::ThreadTeam team;
  std::size_t n = 0, nf = 0, nb = 0;
  // Per grain, internal order.
  std::vector<Body> g;
  std::vector<Vec2> f, ref;  // forces; positions at the last list build
  std::vector<double> tq, mass;
  std::vector<double> efx, efz, etq;  // external loads (tests)
  std::vector<double> bf;             // buffer forcing term of the step (z), per grain
  std::vector<std::int32_t> ext;      // internal index -> State index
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
  // Scratch of the list build.
  std::vector<std::int32_t> cell_of, cell_start, cell_items, cell_walls, fill, order, tmpi;
  struct Pos {
    double x, z, r, pad;
  };
  std::vector<Pos> pos;
  struct Grid {
    bool periodic_z, brute;
    int ncx, ncz;
  };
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
  struct Key {
    std::int32_t b;
    double xi;
  };
  std::vector<Key> hist_keys;
  std::vector<std::int32_t> hist_off, hist_fill;
  // Per-thread scratch for the displacement check, padded against false sharing.
  std::vector<Slot> max_disp2;
  // Thread shares of the free grains, one per phase of a step (thread_shares.hpp): the pair
  // phase (pair forces and forcing terms, between the two barriers) and the end phase (gather,
  // body forces, kicks and drift; thread 0 also does the walls).
  Shares pair_share, end_share;
  // Per thread: where its stepping time went (System::phase_times), padded against false sharing.
  struct alignas(64) PhaseSlot {
    System::PhaseTimes t;
  };
  std::vector<PhaseSlot> phase;
  std::vector<double> ext_fx, ext_fz, ext_tq;  // external loads, State order
  bool has_external = false;

  explicit Impl(State s, int threads)
      : state(std::move(s)), team(threads), max_disp2(static_cast<std::size_t>(std::max(threads, 1))) {
    const std::size_t nt = static_cast<std::size_t>(std::max(threads, 1));
    pair_buf.resize(nt);
    phase.resize(nt);
    for (Shares* S : {&pair_share, &end_share}) {
      S->busy.resize(nt);
      S->cost.assign(nt, 0.0);
      S->rate.assign(nt, 1.0);
    }
  }

  // state_transfer.cpp
  void import_state();
  void export_state();
  std::vector<State::History> current_history() const;
  void permute(const std::vector<std::int32_t>& order);
  // neighbour_list.cpp
  void wrap(bool periodic_z);
  void rebuild(bool geometry_from_ref, bool periodic_z, const std::vector<State::History>& h);
  // rebuild() in parts, so that the team can share them (the step loop's rebuild_now).
  void rebuild_sort(bool geometry_from_ref, bool periodic_z, int parts);
  void index_history(const std::vector<State::History>& h);
  void rebuild_pairs(int t);
  void rebuild_finish(int t, bool geometry_from_ref, const std::function<void()>& sync);
};

}  // namespace nlrheo::dem
