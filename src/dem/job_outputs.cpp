// What a completed DEM job writes (job_outputs.hpp).
#include "job_outputs.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlrheo/core/version.hpp"
#include "nlrheo/dem/walls.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::dem::detail {

namespace {

// Largest offset of the cell's mid-plane from the forcing centre [d] before run.json warns:
// half a grain moves each buffer by a quarter of its forcing width (2 d) relative to its wall.
constexpr double kMidPlaneTolerance = 0.5;

nlohmann::json mean_err(const MeanErr& m) { return {{"mean", m.mean}, {"stderr", m.err}}; }

}  // namespace

WallSurfaces wall_surfaces(const State& st, bool amorphous) {
  if (amorphous)
    return {wall_surface(st, GrainType::kBottomWall).height, wall_surface(st, GrainType::kTopWall).height};
  double bottom = 0, top = 0;
  for (std::size_t p = st.n_free; p < st.n_free + st.n_bottom; ++p) bottom += st.z[p] + st.r[p];
  for (std::size_t p = st.n_free + st.n_bottom; p < st.size(); ++p) top += st.z[p] - st.r[p];
  return {bottom / static_cast<double>(std::max<std::size_t>(st.n_bottom, 1)),
          top / static_cast<double>(std::max<std::size_t>(st.n_top, 1))};
}

nlohmann::json write_profile_tables(const std::filesystem::path& out, const ProfileAccumulator& acc,
                                    const Profiles& pr, const ShearCellScene& sc, const JobSchedule& plan,
                                    const ProfileExtras* extras) {
  io::CsvTable t;
  std::vector<double> c_z, c[12];
  for (std::size_t k = 0; k < pr.z.size(); ++k) {
    c_z.push_back(pr.z[k]);
    const MeanErr q[5] = {pr.phi[k], pr.u_x[k], pr.sigma_zz[k], pr.sigma_xz[k], pr.sigma_xx[k]};
    for (int a = 0; a < 5; ++a) {
      c[2 * a].push_back(q[a].mean);
      c[2 * a + 1].push_back(q[a].err);
    }
    const double Y = std::fabs(pr.sigma_xz[k].mean) / (sc.mu_c * pr.sigma_zz[k].mean);
    const double ry =
        std::hypot(pr.sigma_xz[k].err / pr.sigma_xz[k].mean, pr.sigma_zz[k].err / pr.sigma_zz[k].mean);
    c[10].push_back(Y);
    c[11].push_back(std::fabs(Y) * ry);
  }
  t.add("z", c_z);
  const char* names[12] = {"phi",      "phi_err",      "u_x",      "u_x_err",      "sigma_zz", "sigma_zz_err",
                           "sigma_xz", "sigma_xz_err", "sigma_xx", "sigma_xx_err", "Y",        "Y_err"};
  for (int a = 0; a < 12; ++a) t.add(names[a], c[a]);
  if (extras)
    for (const auto& [name, col] : extras->columns) t.add(name, col);
  const std::string description =
      extras
          ? extras->description
          : fmt::format(
                "nlrheo dem {} ({}): time-averaged profiles of the 2D shear cell\n"
                "units: d = rho = 1, stress in P, velocity in sqrt(P/rho); z = slab centre, slab width {} d\n"
                "phi: exact disk area in the slab; u_x: area(mass)-weighted; sigma = kinetic + contact "
                "(contact virial spread along the centre-to-centre branch line), compressive positive, so "
                "sigma_xz < 0 when the top wall moves +x\n"
                "Y = |sigma_xz| / (mu_c sigma_zz), mu_c = {}; *_err: standard error from {} block averages "
                "of {} samples",
                kVersion, kGitRevision, sc.bin, sc.mu_c, sc.blocks, pr.samples);
  nlohmann::json notes;
  notes["profiles.csv"] = description;
  io::write_file_atomic(out / "profiles.csv", t.to_text());
  {
    // The block means behind the *_err columns, for u_x: the calibration needs them for errors
    // that a mean error per bin cannot give (the common-mode drift of a creeping plug moves
    // every bin of a block together; a block bootstrap of fitted lengths).
    io::CsvTable tb;
    tb.add("z", c_z);
    const auto blocks = acc.block_u_x();
    for (std::size_t b = 0; b < blocks.size(); ++b) tb.add(fmt::format("u_x_block{}", b), blocks[b]);
    notes["profiles_blocks.csv"] = fmt::format(
        "nlrheo dem {} ({}): u_x per averaging block (area-weighted, as u_x in "
        "profiles.csv, whose u_x and u_x_err are the mean and standard error "
        "of these columns); {} blocks of {} time units, slabs of {} d",
        kVersion, kGitRevision, sc.blocks,
        static_cast<double>(plan.total - plan.transient) * plan.dt / sc.blocks, sc.bin);
    io::write_file_atomic(out / "profiles_blocks.csv", tb.to_text());
  }
  return notes;
}

std::string write_wall_series(const std::filesystem::path& out, const ProfileAccumulator& acc, double dt) {
  if (!acc.keeps_wall_series()) return {};
  const auto& v = acc.wall_series();
  constexpr std::size_t m = ProfileAccumulator::kSeries;
  std::vector<double> col[m];
  for (std::size_t k = 0; k + m <= v.size(); k += m) {
    col[0].push_back(v[k] * dt);
    for (std::size_t a = 1; a < m; ++a) col[a].push_back(v[k + a]);
  }
  io::CsvTable tw;
  const char* wn[m] = {
      "t",     "shear_stress_top", "normal_stress_top", "shear_stress_bottom", "normal_stress_bottom",
      "z_top", "z_bottom"};
  for (std::size_t a = 0; a < m; ++a) tw.add(wn[a], col[a]);
  io::write_file_atomic(out / "walls.csv", tw.to_text());
  return fmt::format(
      "nlrheo dem {} ({}): the wall stresses at every sample of the averaging window\n"
      "t: time (d sqrt(rho/P)); stresses in P from the contact forces on each wall per length "
      "L_x: shear > 0 when the top wall moves +x (as run.json's walls.shear_stress_*, whose "
      "means they are), normal > 0 compressive; z_top, z_bottom: mean z of each wall's grain "
      "centres [d]",
      kVersion, kGitRevision);
}

nlohmann::json run_summary(const RunFacts& f, const std::function<void(const std::string&)>& warn) {
  const ShearCellScene& sc = f.sc;
  const State& st = f.sys.state();
  const JobSchedule& plan = f.plan;
  const ProfileAccumulator& acc = f.acc;
  const Profiles& pr = f.pr;
  const double dt = plan.dt, t_c = plan.t_c;
  const std::uint64_t total = plan.total, transient = plan.transient;
  const double lx = st.Lx;
  const WallSurfaces surfaces = wall_surfaces(st, sc.amorphous_walls);
  const double bottom_surface = surfaces.bottom, top_surface = surfaces.top;
  nlohmann::json j;
  j["status"] = "completed";
  j["program"] = {{"name", "nlrheo dem"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["scene_file"] = f.scene_name;
  j["overrides"] = f.overrides;
  j["scene"] = f.resolved_scene;
  j["seed"] = sc.seed;
  j["grains"] = {{"free", st.n_free}, {"bottom_wall", st.n_bottom}, {"top_wall", st.n_top}};
  j["L_x"] = lx;
  j["initial_state"] = !sc.lammps_data.empty() ? "lammps_data" : "prepared packing";
  j["time_step"] = {{"dt", dt}, {"t_c_min", t_c}, {"n_c", plan.contact.n_c}};
  j["steps"] = {{"done", st.step}, {"total", total}, {"resumed_from", f.resumed ? f.start_step : 0}};
  j["transient"] = {{"steps", transient}, {"time", static_cast<double>(transient) * dt}};
  j["averaging"] = {{"steps", total - transient},
                    {"time", static_cast<double>(total - transient) * dt},
                    {"sample_every_steps", plan.sample_steps},
                    {"samples", pr.samples},
                    {"blocks", sc.blocks}};
  const char* mode = sc.mode == WallMode::kVelocity ? "velocity"
                     : sc.mode == WallMode::kStress ? "stress"
                                                    : "fixed";
  j["walls"] = {{"mode", mode},
                {"P_w", sc.P_w},
                {"normal_stress_top", mean_err(pr.top_normal)},
                {"normal_stress_bottom", mean_err(pr.bottom_normal)},
                {"shear_stress_top", mean_err(pr.top_shear)},
                {"shear_stress_bottom", mean_err(pr.bottom_shear)},
                {"velocity_top", mean_err(pr.top_vx)},
                {"velocity_bottom", mean_err(pr.bottom_vx)},
                {"top_wall_centre_z", mean_err(pr.top_z)},
                {"normal_stress_top_every_step",
                 st.sum_steps > 0 ? st.sum_top_fz / (lx * static_cast<double>(st.sum_steps)) : 0.0},
                {"final_gap", top_surface - bottom_surface},
                {"final_mid_plane", 0.5 * (top_surface + bottom_surface)},
                {"normal_control", sc.both_walls_normal ? "both" : "top"}};
  // The buffer forcing is centred on z = 0. A cell whose mid-plane sits far from it has one
  // buffer squeezed against its wall and the other set back: unequal buffers and, when the
  // squeezed buffer pushes grains off a fixed wall, a wall that no longer shears them.
  const double mid = 0.5 * (top_surface + bottom_surface);
  if (sc.g > 0 && std::fabs(mid) > kMidPlaneTolerance) {
    const std::string why = fmt::format(
        "the cell's mid-plane ended {:.2f} d off the buffer forcing centre z = 0 (gap {:.2f} d "
        "against H + 2 Delta = {:.4g} d); walls.normal_control = \"both\" keeps it centred",
        mid, top_surface - bottom_surface, 2 * sc.half_gap());
    j["geometry_warning"] = why;
    if (warn) warn(why);
  }
  if (acc.keeps_wall_series())
    j["walls"]["series"] = {{"file", "walls.csv"},
                            {"rows", acc.wall_series().size() / ProfileAccumulator::kSeries}};
  if (sc.mode == WallMode::kVelocity) {
    j["walls"]["U_w"] = sc.U_w;
  } else if (sc.mode == WallMode::kStress) {
    j["walls"]["tau"] = sc.tau;
    const double n = static_cast<double>(std::max<std::uint64_t>(st.sum_steps, 1));
    j["walls"]["shear_stress_top_every_step"] = -st.sum_top_fx / (lx * n);
    j["walls"]["shear_stress_bottom_every_step"] = st.sum_bottom_fx / (lx * n);
  }
  {
    // Bulk shear rate: least-squares slope of u_x over the bulk slabs (|z| < H/2), block by
    // block; its standard error is that of the block slopes. For a window T = m blocks the
    // error of uncorrelated blocks falls as 1/sqrt(T): per_block lets one check that.
    std::vector<double> slopes;
    for (const auto& ub : acc.block_u_x()) {
      double S = 0, Sz = 0, Szz = 0, Su = 0, Szu = 0;
      for (std::size_t k = 0; k < ub.size(); ++k)
        if (std::fabs(pr.z[k]) < 0.5 * sc.H && std::isfinite(ub[k])) {
          S += 1;
          Sz += pr.z[k];
          Szz += pr.z[k] * pr.z[k];
          Su += ub[k];
          Szu += pr.z[k] * ub[k];
        }
      const double D = S * Szz - Sz * Sz;
      if (S >= 2 && D > 0) slopes.push_back((S * Szu - Sz * Su) / D);
    }
    double m = 0, q = 0;
    for (double v : slopes) m += v;
    if (!slopes.empty()) m /= static_cast<double>(slopes.size());
    for (double v : slopes) q += (v - m) * (v - m);
    const double nb = static_cast<double>(slopes.size());
    j["bulk_shear_rate"] = {{"mean", m},
                            {"stderr", nb > 1 ? std::sqrt(q / (nb - 1) / nb) : 0.0},
                            {"per_block", slopes},
                            {"block_time", static_cast<double>(total - transient) * dt / sc.blocks},
                            {"note", "slope of u_x over |z| < H/2 [1/time], one per averaging block"}};
  }
  const double grains = static_cast<double>(st.size());
  j["performance"] = {
      {"threads", f.sys.threads()},
      {"kernel_isa", kernel_isa()},  // speed only: every instruction set gives the same bits
      {"stepping_seconds_this_process", f.loop_seconds},
      {"steps_this_process", f.loop_steps},
      {"particle_steps_per_second",
       f.loop_seconds > 0 ? grains * static_cast<double>(f.loop_steps) / f.loop_seconds : 0.0},
      {"note", "particles = free + wall grains (as LAMMPS counts atoms); stepping loop only"}};
  // Where each thread's stepping time went (this process; waiting = loop - the three parts).
  nlohmann::json phases = nlohmann::json::array();
  for (const auto& pt : f.sys.phase_times())
    phases.push_back({{"pairs", pt.pairs}, {"end", pt.end}, {"rebuild", pt.rebuild}, {"loop", pt.total}});
  j["performance"]["thread_seconds"] = phases;
  return j;
}

}  // namespace nlrheo::dem::detail
