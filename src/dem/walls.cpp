// Amorphous rough walls: slabs cut from a sheared packing made by the kernel (walls.hpp).
#include "nlrheo/dem/walls.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::dem {

namespace {
// The packing the slabs are cut from: rigid grains (overlaps ~ P/k_n = 1e-4 d), sheared slowly
// (I ~ 2 U/h ~ 0.04) to a strain of ~4, then at rest. The seed is the scene's, mixed with a
// constant so that the slabs do not repeat the free grains' diameters.
constexpr double kMakerStiffness = 1e4, kMakerStepsPerContact = 25;
constexpr double kMakerShearSpeed = 0.25, kMakerShearTime = 100, kMakerRelaxTime = 20;
constexpr double kBandGap = 1.0;     // each band starts this far from the packing's mid-plane [d]
constexpr double kWallMargin = 2.5;  // and ends this far from the row walls [d]
constexpr std::uint64_t kMakerSeedMix = 0xa11c0a57ULL;
constexpr double kEnvelopeStep = 0.01, kLeakGrid = 0.02;

double periodic(double dx, double Lx) { return dx - Lx * std::round(dx / Lx); }
}  // namespace

WallSurface wall_surface(const std::vector<double>& x, const std::vector<double>& z,
                         const std::vector<double>& r, double Lx, bool up) {
  const double s = up ? 1.0 : -1.0;  // work on s z: the envelope is then always a maximum
  const std::size_t M = static_cast<std::size_t>(std::ceil(Lx / kEnvelopeStep));
  const double dx = Lx / static_cast<double>(M);
  std::vector<double> h(M, -std::numeric_limits<double>::infinity());
  std::vector<std::size_t> who(M, x.size());
  for (std::size_t p = 0; p < x.size(); ++p) {
    const long i0 = static_cast<long>(std::ceil((x[p] - r[p]) / dx - 0.5));
    const long i1 = static_cast<long>(std::floor((x[p] + r[p]) / dx - 0.5));
    for (long i = i0; i <= i1; ++i) {
      const double d = (static_cast<double>(i) + 0.5) * dx - x[p];
      const double v = s * z[p] + std::sqrt(std::max(0.0, r[p] * r[p] - d * d));
      const long m = static_cast<long>(M);
      const std::size_t k = static_cast<std::size_t>(((i % m) + m) % m);
      if (v > h[k]) h[k] = v, who[k] = p;
    }
  }
  // Samples no grain covers (gaps of a row wall, narrower than any grain) have no height and
  // are left out of the roughness.
  std::vector<char> exposed(x.size(), 0);
  double sum = 0, sum2 = 0, n = 0;
  for (std::size_t k = 0; k < M; ++k) {
    if (who[k] == x.size()) continue;
    exposed[who[k]] = 1;
    sum += h[k];
    sum2 += h[k] * h[k];
    n += 1;
  }
  WallSurface out;
  double tops = 0;
  for (std::size_t p = 0; p < x.size(); ++p)
    if (exposed[p]) {
      tops += s * z[p] + r[p];
      ++out.exposed;
    }
  out.height = out.exposed > 0 ? s * tops / static_cast<double>(out.exposed) : 0.0;
  const double mean = n > 0 ? sum / n : 0.0;
  out.roughness = n > 0 ? std::sqrt(std::max(0.0, sum2 / n - mean * mean)) : 0.0;
  return out;
}

WallSurface wall_surface(const State& s, GrainType wall) {
  const std::size_t b = wall == GrainType::kBottomWall ? s.n_free : s.n_free + s.n_bottom;
  const std::size_t e = wall == GrainType::kBottomWall ? s.n_free + s.n_bottom : s.size();
  const auto slice = [&](const std::vector<double>& v) {
    return std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(b),
                               v.begin() + static_cast<std::ptrdiff_t>(e));
  };
  return wall_surface(slice(s.x), slice(s.z), slice(s.r), s.Lx, wall == GrainType::kBottomWall);
}

bool slab_leaks(const WallSlab& w, double Lx, double probe) {
  if (w.x.empty()) return true;
  const double h = kLeakGrid, q = probe - 2 * h;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t p = 0; p < w.x.size(); ++p) {
    lo = std::min(lo, w.z[p] - w.r[p]);
    hi = std::max(hi, w.z[p] + w.r[p]);
  }
  lo -= 1.0, hi += 1.0;  // a free row above and below the slab
  const long nx = static_cast<long>(std::ceil(Lx / h)), nz = static_cast<long>(std::ceil((hi - lo) / h)) + 1;
  const double gx = Lx / static_cast<double>(nx);
  std::vector<char> blocked(static_cast<std::size_t>(nx * nz), 0);
  for (std::size_t p = 0; p < w.x.size(); ++p) {
    const double R = w.r[p] + q;
    const long i0 = static_cast<long>(std::floor((w.x[p] - R) / gx)),
               i1 = static_cast<long>(std::ceil((w.x[p] + R) / gx));
    const long j0 = std::max(0L, static_cast<long>(std::floor((w.z[p] - R - lo) / h)));
    const long j1 = std::min(nz - 1, static_cast<long>(std::ceil((w.z[p] + R - lo) / h)));
    for (long i = i0; i <= i1; ++i)
      for (long j = j0; j <= j1; ++j) {
        const double dx = periodic(static_cast<double>(i) * gx - w.x[p], Lx),
                     dz = lo + static_cast<double>(j) * h - w.z[p];
        if (dx * dx + dz * dz < R * R) blocked[static_cast<std::size_t>(j * nx + ((i % nx) + nx) % nx)] = 1;
      }
  }
  // Flood the free grid points from the top row; a leak reaches the bottom row.
  std::vector<char> seen(blocked.size(), 0);
  std::deque<long> todo;
  for (long i = 0; i < nx; ++i) {
    const long c = (nz - 1) * nx + i;
    if (!blocked[static_cast<std::size_t>(c)]) seen[static_cast<std::size_t>(c)] = 1, todo.push_back(c);
  }
  while (!todo.empty()) {
    const long c = todo.front();
    todo.pop_front();
    const long i = c % nx, j = c / nx;
    if (j == 0) return true;
    const long next[4] = {j * nx + (i + 1) % nx, j * nx + (i + nx - 1) % nx, (j - 1) * nx + i,
                          j + 1 < nz ? (j + 1) * nx + i : c};
    for (long m : next)
      if (!blocked[static_cast<std::size_t>(m)] && !seen[static_cast<std::size_t>(m)])
        seen[static_cast<std::size_t>(m)] = 1, todo.push_back(m);
  }
  return false;
}

AmorphousWalls make_amorphous_walls(const ShearCellScene& sc, double Lx) {
  const double t = sc.amorphous_thickness;
  ShearCellScene m;
  m.mu_p = sc.mu_p;
  m.e = sc.e;
  m.damp_t = sc.damp_t;
  m.polydispersity = sc.polydispersity;
  m.kn_over_P = kMakerStiffness;
  m.n_c = kMakerStepsPerContact;
  m.seed = sc.seed ^ kMakerSeedMix;
  m.H = 2 * (t + kBandGap + kWallMargin);
  m.Delta = 0;
  m.L_x = Lx;
  m.N = std::llround(kPhiEstimate * Lx * m.H / mean_grain_area(m.polydispersity));
  m.mode = WallMode::kVelocity;
  m.U_w = kMakerShearSpeed;
  m.P_w = 1;
  m.both_walls_normal = true;
  // Rough row walls (grains 1.2 d apart, set back by up to 0.9 d, scaled with the smallest
  // grain as walls.spacing's bound): next to flat rows the packing is layered 1 d apart over
  // more than 5 d (measured: centre counts per half diameter alternating 6-37), which a slab cut
  // from it would keep; with these walls the bands are uniform (18-27 per half diameter).
  m.wall_spacing = 1.2 * (1 - m.polydispersity) / 0.8;
  m.wall_roughness = 0.9 * (1 - m.polydispersity) / 0.8;
  State st = prepare_packing(m);
  Drive d = drive(m);
  for (const auto& [u, time] :
       {std::pair{kMakerShearSpeed, kMakerShearTime}, std::pair{0.0, kMakerRelaxTime}}) {
    d.U_w = u;
    System sys(std::move(st), contact_params(m), d, 1);
    sys.advance(static_cast<std::uint64_t>(std::ceil(time / sys.dt())));
    st = sys.state();
  }
  // Both walls carry P_w symmetrically: the mid-plane between their surfaces stays where it was.
  const double mid =
      0.5 * (wall_surface(st, GrainType::kBottomWall).height + wall_surface(st, GrainType::kTopWall).height);
  AmorphousWalls w;
  for (std::size_t p = 0; p < st.n_free; ++p) {
    const double z = st.z[p] - mid;
    WallSlab* slab = (z <= -kBandGap && z > -kBandGap - t) ? &w.bottom
                     : (z >= kBandGap && z < kBandGap + t) ? &w.top
                                                           : nullptr;
    if (!slab) continue;
    slab->x.push_back(st.x[p] - Lx * std::floor(st.x[p] / Lx));
    slab->z.push_back(z);
    slab->r.push_back(st.r[p]);
  }
  for (WallSlab* slab : {&w.bottom, &w.top}) {
    const double probe = 0.5 * (1 - sc.polydispersity);
    if (slab_leaks(*slab, Lx, probe))
      throw InputError(
          fmt::format("walls.amorphous_thickness = {}: a wall slab cut from the packing lets a grain "
                      "of diameter {} d through; use a thicker wall",
                      t, 2 * probe));
    const double surface = wall_surface(slab->x, slab->z, slab->r, Lx, slab == &w.bottom).height;
    for (double& z : slab->z) z -= surface;
  }
  return w;
}

SurfacePair add_amorphous_walls(State& s, const AmorphousWalls& w, double bottom_surface, double top_clear) {
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t p = 0; p < w.top.z.size(); ++p) lowest = std::min(lowest, w.top.z[p] - w.top.r[p]);
  const SurfacePair out{bottom_surface, top_clear + 0.05 - lowest};
  for (int k = 0; k < 2; ++k) {
    const WallSlab& slab = k == 0 ? w.bottom : w.top;
    const double z0 = k == 0 ? out.bottom : out.top;
    for (std::size_t p = 0; p < slab.x.size(); ++p) {
      s.x.push_back(slab.x[p]);
      s.z.push_back(z0 + slab.z[p]);
      s.r.push_back(slab.r[p]);
      s.vx.push_back(0);
      s.vz.push_back(0);
      s.w.push_back(0);
      s.type.push_back(k == 0 ? GrainType::kBottomWall : GrainType::kTopWall);
    }
  }
  s.n_bottom = w.bottom.x.size();
  s.n_top = w.top.x.size();
  return out;
}

bool overlaps_slab(const WallSlab& slab, double surface, double Lx, double x, double z, double r) {
  for (std::size_t p = 0; p < slab.x.size(); ++p) {
    const double dx = periodic(x - slab.x[p], Lx), dz = z - (surface + slab.z[p]), rs = r + slab.r[p];
    if (dx * dx + dz * dz < rs * rs) return true;
  }
  return false;
}

}  // namespace nlrheo::dem
