#include "nlrheo/dem/shear_cell.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/value_ranges.hpp"
#include "nlrheo/dem/walls.hpp"
#include "nlrheo/rheology/paper_materials.hpp"
#include "scene_keys.hpp"

namespace nlrheo::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Grain diameters are uniform in [1 - w, 1 + w] d, w = dem.polydispersity (the paper's +-20 %:
// w = 0.2, the default), for free and wall grains alike.
// Fewer than 10 steps per contact time: Verlet on a spring of period 2 t_c is unstable at
// omega dt = 2, and the restitution is already off by several per cent near n_c = 10.
constexpr double kMinStepsPerContact = 10;
// Largest centre distance of neighbouring wall grains: the gap, distance minus the two smallest
// wall radii (1 - w), stays below the smallest free grain (1 - w) with a margin: 1.55 d at w = 0.2.
double max_wall_reach(double w) { return 1.55 * (1 - w) / 0.8; }

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

std::optional<double> paper_mu_c(double mu_p) {
  // Exact comparison on purpose: the scene's text is the key ("0.4" always reads as the same
  // double), and a grain of any other friction, however close, has no value in the paper.
  for (const PaperMaterial& m : kPaperMaterials)
    if (mu_p == m.mu_p) return m.mu_c;
  return std::nullopt;
}

double mean_grain_area(double w) {
  // <d^2> for d uniform on [a, b] is (a^2 + a b + b^2)/3.
  const double a = 1 - w, b = 1 + w;
  const double d2 = (a * a + a * b + b * b) / 3.0;
  return kPi * d2 / 4.0;
}

void sort_for_locality(State& s) {
  // Rows of 1.5 d in z, then x: threads own contiguous index ranges, which are then slabs of
  // the cell, and the grains of a slab share few contacts with the other thread's. Grains
  // diffuse slowly across z under shear, so the order keeps its value for a long run.
  const std::size_t n = s.n_free;
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = k;
  auto row = [&](std::size_t k) { return std::floor(s.z[k] / 1.5); };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double ra = row(a), rb = row(b);
    return ra < rb || (ra == rb && s.x[a] < s.x[b]);
  });
  auto permute = [&](auto& v) {
    auto copy = v;
    for (std::size_t k = 0; k < n; ++k) v[k] = copy[order[k]];
  };
  permute(s.x);
  permute(s.z);
  permute(s.r);
  permute(s.vx);
  permute(s.vz);
  permute(s.w);
  permute(s.type);
}

// The key groups the shear cell and the incline share (scene_keys.hpp), read in the shear
// cell's order.
void read_grain_keys(ParamReader& p, ShearCellScene& s) {
  s.mu_p = p.get("dem.mu_p", s.mu_p, rules::non_negative, ranges::kGrainFriction);
  s.e = p.get_double("dem.e", s.e);
  if (!(s.e > 0 && s.e <= 1)) p.fail("dem.e", "must be in (0, 1]");
  s.damp_t = p.get("dem.damp_t", s.damp_t, rules::non_negative, ranges::kTangentialDamping);
  if (s.damp_t > 0 && s.mu_p == 0)
    p.fail("dem.damp_t", "must be 0 with dem.mu_p = 0 (frictionless grains have no tangential force)");
  // Read only when given, so scenes (and run.json files) without it stay as they were.
  if (p.has("dem.polydispersity")) {
    s.polydispersity = p.get_double("dem.polydispersity");
    if (!(s.polydispersity >= 0 && s.polydispersity <= 0.4))
      p.fail("dem.polydispersity", "must be in [0, 0.4] (diameters uniform in [1 - w, 1 + w] d)");
  }
  s.kn_over_P = p.get("dem.kn_over_P", s.kn_over_P, rules::positive, ranges::kStiffness);
  if (p.has("dem.dt") && p.has("dem.n_c")) p.fail("dem.dt", "give either dem.dt or dem.n_c, not both");
  if (p.has("dem.dt")) {
    s.dt = p.get("dem.dt", rules::positive);
  } else {
    s.n_c = p.get_double("dem.n_c", s.n_c);
    if (!(s.n_c >= kMinStepsPerContact))
      p.fail("dem.n_c", fmt::format("must be >= {} (steps per contact time)", kMinStepsPerContact));
    p.in_range("dem.n_c", s.n_c, ranges::kStepsPerContact);
  }
  const long long seed = p.get_int("dem.seed", 1);
  if (seed < 0) p.fail("dem.seed", "must be >= 0");
  s.seed = static_cast<std::uint64_t>(seed);
}

void check_dt_bound(ParamReader& p, const ShearCellScene& s) {
  if (s.dt > 0) {
    // More than 1e4 steps per contact time only costs (and a tiny dt never ends a run); t_c of
    // the lightest pair the polydispersity allows, as dem/system.hpp computes it.
    const double t_c = lightest_pair_contact_time(s);
    if (t_c / s.dt > ranges::kStepsPerContact.hi)
      p.fail("dem.dt", fmt::format("must be >= t_c/{:g} = {:.4g} (t_c = {:.4g} of the lightest pair): {}",
                                   ranges::kStepsPerContact.hi, t_c / ranges::kStepsPerContact.hi, t_c,
                                   ranges::kStepsPerContact.why));
  }
}

void read_base_shape_keys(ParamReader& p, ShearCellScene& s, bool from_file) {
  const double reach_max = max_wall_reach(s.polydispersity);
  // Read only when given (as the two below), so scenes (and run.json files) without it stay as
  // they were.
  if (p.has("walls.construction")) {
    const std::string c = p.get_string("walls.construction");
    if (c != "row" && c != "amorphous")
      p.fail("walls.construction",
             "must be \"row\" (one row of glued grains) or \"amorphous\" (a slab "
             "cut from a sheared packing of the same grains)");
    s.amorphous_walls = c == "amorphous";
    if (s.amorphous_walls && from_file)
      p.fail("walls.construction",
             "\"amorphous\" cannot be combined with init.lammps_data (the walls are the file's)");
    for (const char* row_key : {"walls.spacing", "walls.roughness"})
      if (s.amorphous_walls && p.has(row_key))
        p.fail(row_key, "applies to walls.construction = \"row\" only");
  }
  if (p.has("walls.amorphous_thickness")) {
    s.amorphous_thickness = p.get_double("walls.amorphous_thickness");
    if (!s.amorphous_walls) p.fail("walls.amorphous_thickness", "needs walls.construction = \"amorphous\"");
    // Thinner slabs are two grain layers or less, which can open gaps; thicker ones only cost.
    if (!(s.amorphous_thickness >= 2 && s.amorphous_thickness <= 5))
      p.fail("walls.amorphous_thickness", "must be in [2, 5] d (slab thickness)");
  }
  // Read only when given, so scenes (and run.json files) without it stay as they were.
  if (p.has("walls.spacing")) {
    s.wall_spacing = p.get_double("walls.spacing");
    // Upper bound: the widest gap (spacing - smallest wall grain) must stay below the
    // smallest free grain, or grains could pass through the wall.
    if (!(s.wall_spacing >= 1.0 && s.wall_spacing <= reach_max))
      p.fail("walls.spacing", fmt::format("must be in [1, {:.4g}] d at dem.polydispersity = {} (wider gaps "
                                          "would let grains through the wall)",
                                          reach_max, s.polydispersity));
  }
}

void read_roughness_key(ParamReader& p, ShearCellScene& s) {
  const double reach_max = max_wall_reach(s.polydispersity);
  if (p.has("walls.roughness")) {
    s.wall_roughness = p.get_double("walls.roughness");
    // Wall grains sit up to `roughness` further back than their neighbours; the widest gap,
    // between centres sqrt(spacing^2 + roughness^2) apart, must stay closed as for spacing.
    const double reach = std::hypot(s.wall_spacing, s.wall_roughness);
    if (!(s.wall_roughness >= 0 && reach <= reach_max))
      p.fail("walls.roughness",
             fmt::format("must be >= 0 with sqrt(spacing^2 + roughness^2) <= {} d (spacing {}: "
                         "roughness <= {:.3g}); wider gaps would let grains through the wall",
                         reach_max, s.wall_spacing,
                         std::sqrt(std::max(0.0, reach_max * reach_max - s.wall_spacing * s.wall_spacing))));
  }
}

void read_run_measure_keys(ParamReader& p, ShearCellScene& s) {
  auto duration = [&](const char* key, double v) { return p.in_range(key, v, ranges::kDuration); };
  s.t_transient = duration("run.t_transient", p.get("run.t_transient", s.t_transient, rules::non_negative));
  if (p.has("run.steps")) {
    if (p.has("run.t_average")) p.fail("run.steps", "give either run.steps or run.t_average, not both");
    s.steps = p.get_int("run.steps");
    if (s.steps < 1) p.fail("run.steps", "must be >= 1");
    s.t_average = 0;
  } else {
    s.t_average = duration("run.t_average", p.get("run.t_average", s.t_average, rules::positive));
  }
  s.sample_every = duration("run.sample_every", p.get("run.sample_every", s.sample_every, rules::positive));
  s.checkpoint_every = duration("run.checkpoint_every",
                                p.get("run.checkpoint_every", s.checkpoint_every, rules::non_negative));

  s.bin = p.get("measure.bin", s.bin, rules::positive);
  if (s.bin > 0.5) p.fail("measure.bin", "must be <= 0.5 (half a grain diameter)");
  p.in_range("measure.bin", s.bin, ranges::kBin);
  const long long blocks = p.get_int("measure.blocks", s.blocks);
  if (blocks < 2 || blocks > 10000) p.fail("measure.blocks", "must be in [2, 10000]");
  s.blocks = static_cast<int>(blocks);
  // Default: the paper's value for its two grain frictions; any other grain must give its own.
  const std::optional<double> paper = paper_mu_c(s.mu_p);
  if (!paper && !p.has("measure.mu_c"))
    p.fail("measure.mu_c",
           fmt::format("required with dem.mu_p = {:g}: the default, the paper's mu_c, exists for "
                       "dem.mu_p = 0 and 0.4 only",
                       s.mu_p));
  s.mu_c = paper ? p.get("measure.mu_c", *paper, rules::positive) : p.get("measure.mu_c", rules::positive);
  // Read only when given, so scenes (and run.json files) without it stay as they were.
  if (p.has("measure.wall_series")) s.wall_series = p.get_bool("measure.wall_series", false);
}

ShearCellScene read_shear_cell_scene(ParamReader& p, const std::filesystem::path& scene_dir) {
  ShearCellScene s;
  read_grain_keys(p, s);

  s.H = p.get("cell.H", s.H, rules::positive, ranges::kLength);
  s.Delta = p.get("cell.Delta", s.Delta, rules::non_negative, ranges::kLength);
  if (!(2 * s.half_gap() >= 3)) p.fail("cell.H", "H + 2 Delta must be >= 3 d");

  const bool from_file = p.has("init.lammps_data");
  if (from_file) {
    const std::filesystem::path f = p.get_string("init.lammps_data");
    s.lammps_data = f.is_absolute() ? f : scene_dir / f;
    if (p.has("dem.N")) p.fail("dem.N", "cannot be combined with init.lammps_data (N is the file's)");
    if (p.has("cell.L_x")) p.fail("cell.L_x", "cannot be combined with init.lammps_data (L_x is the file's)");
    s.N = 0;
  } else if (p.has("cell.L_x")) {
    if (p.has("dem.N")) p.fail("cell.L_x", "give either cell.L_x or dem.N, not both");
    s.L_x = p.get("cell.L_x", rules::positive, ranges::kLength);
    const double n = kPhiEstimate * s.L_x * 2 * s.half_gap() / mean_grain_area(s.polydispersity);
    if (n > 1e8) p.fail("cell.L_x", fmt::format("box holds {:.3g} grains: at most 1e8 (as dem.N)", n));
    s.N = std::llround(n);
    if (s.N < 1) p.fail("cell.L_x", "box holds no grain");
  } else {
    s.N = p.get_int("dem.N", s.N);
    if (s.N < 1 || s.N > 100000000) p.fail("dem.N", "must be in [1, 1e8]");
  }

  const bool has_u = p.has("walls.U_w"), has_tau = p.has("walls.tau");
  if (has_u && has_tau) p.fail("walls.tau", "give either walls.U_w or walls.tau, not both");
  if (!has_u && !has_tau) p.fail("walls.U_w", "required key is missing (give walls.U_w or walls.tau)");
  if (has_u) {
    s.mode = WallMode::kVelocity;
    s.U_w = p.get("walls.U_w", ranges::kWallVelocity);
  } else {
    s.mode = WallMode::kStress;
    s.tau = p.get_double("walls.tau");
  }
  s.P_w = p.get("walls.P_w", s.P_w, rules::positive, ranges::kScale);
  check_dt_bound(p, s);
  read_base_shape_keys(p, s, from_file);
  // Read only when given, so scenes (and run.json files) without it stay as they were.
  if (p.has("walls.normal_control")) {
    const std::string nc = p.get_string("walls.normal_control");
    if (nc != "top" && nc != "both")
      p.fail("walls.normal_control",
             "must be \"top\" (bottom wall fixed in z) or \"both\" (both walls carry P_w)");
    s.both_walls_normal = nc == "both";
  }
  read_roughness_key(p, s);
  if (s.mode == WallMode::kStress && !(std::fabs(s.tau) < 10 * s.P_w))
    p.fail("walls.tau", "must satisfy |tau| < 10 P_w (grains cannot hold a larger stress ratio)");
  s.g = p.get("buffer.g", s.g, rules::non_negative);
  if (s.g > ranges::kMaxBufferForcing * s.P_w)
    p.fail("buffer.g",
           fmt::format("must be <= {:g} walls.P_w = {:g} (the buffers raise P by ~1.8 g: beyond, the bulk "
                       "leaves the rigid regime)",
                       ranges::kMaxBufferForcing, ranges::kMaxBufferForcing * s.P_w));

  read_run_measure_keys(p, s);
  return s;
}

double box_length(const ShearCellScene& s) {
  if (s.L_x > 0) return s.L_x;
  return static_cast<double>(s.N) * mean_grain_area(s.polydispersity) / (kPhiEstimate * 2 * s.half_gap());
}

State prepare_packing(const ShearCellScene& sc) {
  std::mt19937_64 rng(sc.seed);
  const double d_min = 1 - sc.polydispersity, d_max = 1 + sc.polydispersity;
  auto diameter = [&] { return d_min + (d_max - d_min) * uniform01(rng); };
  const double Lx = box_length(sc);
  const double L = sc.half_gap();
  State s;
  s.Lx = Lx;
  // Free grains by random sequential addition at packing fraction ~0.5 (fast, no overlaps,
  // disordered: a lattice start stays layered for a long time under slow shear) in a box
  // taller than the cell; the top wall compacts them under P_w during the transient.
  const std::size_t N = static_cast<std::size_t>(sc.N);
  constexpr double kPhiInsert = 0.5;
  double height = static_cast<double>(N) * mean_grain_area(sc.polydispersity) / (kPhiInsert * Lx) + d_max;
  const double cs = d_max;  // cell size: any overlapping pair is in adjacent cells
  const int ncx = std::max(1, static_cast<int>(std::floor(Lx / cs)));
  std::vector<std::vector<std::size_t>> cells;
  int ncz = 0;
  auto cell_index = [&](double x, double z, int& cx, int& cz) {
    cx = std::min(ncx - 1, static_cast<int>(x / Lx * ncx));
    cz = static_cast<int>((z + L) / cs);
  };
  auto grow = [&](double h) {
    ncz = static_cast<int>(std::ceil(h / cs)) + 1;
    cells.resize(static_cast<std::size_t>(ncx * ncz));
  };
  grow(height);
  // Amorphous walls: the bottom slab is there before the free grains, which must not overlap it.
  std::optional<AmorphousWalls> slabs;
  if (sc.amorphous_walls) slabs = make_amorphous_walls(sc, Lx);
  double z_top = -L;
  for (std::size_t k = 0; k < N; ++k) {
    const double d = diameter();
    const double rr = 0.5 * d;
    for (int attempt = 0;; ++attempt) {
      if (attempt > 0 && attempt % 2000 == 0) {  // crowded: make room above (deterministic)
        height += d_max;
        grow(height);
      }
      const double x = Lx * uniform01(rng);
      const double z = -L + rr + (height - d) * uniform01(rng);
      int cx, cz;
      cell_index(x, z, cx, cz);
      bool ok = true;
      for (int oz = -1; oz <= 1 && ok; ++oz) {
        const int qz = cz + oz;
        if (qz < 0 || qz >= ncz) continue;
        for (int ox = -1; ox <= 1 && ok; ++ox) {
          const int qx = ((cx + ox) % ncx + ncx) % ncx;
          for (std::size_t q : cells[static_cast<std::size_t>(qz * ncx + qx)]) {
            double dx = x - s.x[q];
            dx -= Lx * std::round(dx / Lx);
            const double dz = z - s.z[q], rs = rr + s.r[q];
            if (dx * dx + dz * dz < rs * rs) {
              ok = false;
              break;
            }
          }
        }
      }
      if (!ok || (slabs && overlaps_slab(slabs->bottom, -L, Lx, x, z, rr))) continue;
      cells[static_cast<std::size_t>(cz * ncx + cx)].push_back(k);
      s.x.push_back(x);
      s.z.push_back(z);
      s.r.push_back(rr);
      s.vx.push_back(0.1 * (uniform01(rng) - 0.5));
      s.vz.push_back(0.1 * (uniform01(rng) - 0.5));
      s.w.push_back(0);
      s.type.push_back(GrainType::kFree);
      z_top = std::max(z_top, z + rr);
      break;
    }
  }
  s.n_free = N;
  sort_for_locality(s);
  if (slabs) {
    // Surfaces as the row wall's (walls.hpp): the bottom one at -L, the top slab just clear of
    // the free grains; with both walls loaded the cell is centred on the surfaces' mid-plane.
    const SurfacePair sp = add_amorphous_walls(s, *slabs, -L, z_top);
    if (sc.both_walls_normal)
      for (double& z : s.z) z -= 0.5 * (sp.bottom + sp.top);
    const std::size_t n = s.size();
    s.fx.assign(n, 0);
    s.fz.assign(n, 0);
    s.tq.assign(n, 0);
    return s;
  }
  // Walls: one layer each, centres 0.5 d behind the surface, spacing about walls.spacing (1 d).
  // walls.roughness sets each wall grain back by a random depth in [0, roughness] (away from the
  // cell, so nothing protrudes past the nominal surface): free grains then seat in pockets
  // whose sides are steep, which a flat row of frictionless disks cannot offer. The depths come
  // from their own generator, so walls without roughness are exactly as before.
  const std::size_t nw =
      std::max<std::size_t>(3, static_cast<std::size_t>(std::llround(Lx / sc.wall_spacing)));
  const double aw = Lx / static_cast<double>(nw);
  std::mt19937_64 depth_rng(sc.seed ^ 0x5eedf0a11ULL);
  for (int wall = 0; wall < 2; ++wall) {
    const double zc = wall == 0 ? -L - 0.5 : z_top + 0.5 + 0.05;
    const double outward = wall == 0 ? -1.0 : 1.0;
    for (std::size_t k = 0; k < nw; ++k) {
      const double depth = sc.wall_roughness > 0 ? sc.wall_roughness * uniform01(depth_rng) : 0.0;
      s.x.push_back((static_cast<double>(k) + 0.5) * aw);
      s.z.push_back(zc + outward * depth);
      s.r.push_back(0.5 * diameter());
      s.vx.push_back(0);
      s.vz.push_back(0);
      s.w.push_back(0);
      s.type.push_back(wall == 0 ? GrainType::kBottomWall : GrainType::kTopWall);
    }
  }
  s.n_bottom = nw;
  s.n_top = nw;
  if (sc.both_walls_normal) centre_between_walls(s);
  const std::size_t n = s.size();
  s.fx.assign(n, 0);
  s.fz.assign(n, 0);
  s.tq.assign(n, 0);
  return s;
}

void centre_between_walls(State& s) {
  double bottom = 0, top = 0;
  for (std::size_t p = s.n_free; p < s.n_free + s.n_bottom; ++p) bottom += s.z[p];
  for (std::size_t p = s.n_free + s.n_bottom; p < s.size(); ++p) top += s.z[p];
  const double mid = 0.5 * (bottom / static_cast<double>(std::max<std::size_t>(s.n_bottom, 1)) +
                            top / static_cast<double>(std::max<std::size_t>(s.n_top, 1)));
  for (double& z : s.z) z -= mid;
  for (double& z : s.z_ref) z -= mid;
}

ContactParams contact_params(const ShearCellScene& s) {
  return {.kn = s.kn_over_P * s.P_w, .e = s.e, .mu_p = s.mu_p, .n_c = s.n_c, .damp_t = s.damp_t};
}

Drive drive(const ShearCellScene& s) {
  return {.mode = s.mode,
          .U_w = s.U_w,
          .tau = s.tau,
          .P_w = s.P_w,
          .both_walls_normal = s.both_walls_normal,
          .g = s.g,
          .z_c = 0.5 * (s.H + s.Delta)};
}

double lightest_pair_contact_time(const ShearCellScene& s) {
  return contact_time(s.kn_over_P * s.P_w, s.e, 0.5 * disk_mass(0.5 * (1 - s.polydispersity)));
}

double shortest_contact_time(const State& state, const ContactParams& c) {
  double m_min = 0;
  for (std::size_t p = 0; p < state.n_free; ++p) {
    const double m = disk_mass(state.r[p]);
    m_min = (m_min == 0) ? m : std::min(m_min, m);
  }
  return contact_time(c.kn, c.e, state.n_free >= 2 ? 0.5 * m_min : m_min);
}

}  // namespace nlrheo::dem
