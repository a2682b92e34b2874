// The neighbour list (system_impl.hpp): positions wrapped into the box, free grains sorted by
// cell, the pair search in parts that a team's threads may run at once, and the tables built
// from it (pair arrays, pairs by second grain, the gather's table, the threads' shares). The
// list and every table are the same for any number of parts, so results never depend on the
// thread count.
#include <algorithm>
#include <cmath>

#include "system_impl.hpp"

namespace nlrheo::dem {

using detail::kSkin;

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

// Sorts the free grains by cell and rebuilds the neighbour list from the current positions
// (geometry_from_ref: from ref, the positions of a previous build being restored), carrying
// over the tangential springs h (pairs in State indices, i < j).
void System::Impl::rebuild(bool geometry_from_ref, bool periodic_z, const std::vector<State::History>& h) {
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
        order[static_cast<std::size_t>(
            fill[static_cast<std::size_t>(cell_of[static_cast<std::size_t>(q)])]++)] = q;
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
    while (a < cell_start[c + 1] && static_cast<std::size_t>(cell_items[static_cast<std::size_t>(a)]) < nf)
      ++a;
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
          else if (c == ci)
            a0 = static_cast<std::int32_t>(i) - cell_items[static_cast<std::size_t>(cell_start[cu])] +
                 cell_start[cu] + 1;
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
          for (std::int32_t u = hist_off[static_cast<std::size_t>(a)];
               u < hist_off[static_cast<std::size_t>(a) + 1]; ++u)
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
      inc[static_cast<std::size_t>(B.inc_at[static_cast<std::size_t>(pj[k])]++)] =
          static_cast<std::int32_t>(k);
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
    std::fill(entry.begin() + chunk_at[c0], entry.begin() + chunk_at[c1],
              static_cast<std::int32_t>(np) * rec);
    std::fill(sums.begin() + static_cast<std::ptrdiff_t>(c0 * C),
              sums.begin() + static_cast<std::ptrdiff_t>(c1 * C), detail::ForceSum{});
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
  std::vector<double> cost(nf);
  for (std::size_t i = 0; i < nf; ++i) cost[i] = 1.0 + pairs_of(i);
  detail::balance(pair_share, team.size(), cost, 0.0, 1);
  for (std::size_t i = 0; i < nf; ++i) cost[i] = 4.0 + pairs_of(i) + incoming(i);
  detail::balance(end_share, team.size(), cost, walls, detail::kChunk);
}

}  // namespace nlrheo::dem
