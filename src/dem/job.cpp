#include "nlrheo/dem/job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <mutex>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <optional>

#include <unistd.h>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/dem/lammps_data.hpp"
#include "nlrheo/dem/measure.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"
#include "nlrheo/dem/walls.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/scene/param_reader.hpp"
#include "nlrheo/io/plot.hpp"

namespace nlrheo::dem {

namespace {

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) { g_signal = sig; }

// Installs SIGINT/SIGTERM handlers while at least one job runs and restores the previous ones
// when the last ends. Counted, because `nlrheo pipeline` runs several jobs at once on threads:
// a signal then reaches every running job (each checkpoints and returns), and the handlers
// stay installed until the last of them has finished.
class SignalGuard {
 public:
  SignalGuard() {
    std::lock_guard lock(mutex_);
    if (count_++ > 0) return;
    g_signal = 0;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalGuard() {
    std::lock_guard lock(mutex_);
    if (--count_ > 0) return;
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  static inline std::mutex mutex_;
  static inline int count_ = 0;
  static inline struct sigaction old_int_ {}, old_term_ {};
};

// Minimum period: the min-image convention needs L_x > 2 (2 r_max + skin) = 3 d.
constexpr double kMinLx = 3.0;

// Mean surface heights of the two walls: row walls, the wall-grain centres -+ radii; amorphous
// walls, the same over the grains exposed to the cell (walls.hpp).
struct WallSurfaces { double bottom, top; };
WallSurfaces wall_surfaces(const State& st, bool amorphous) {
  if (amorphous)
    return {wall_surface(st, GrainType::kBottomWall).height, wall_surface(st, GrainType::kTopWall).height};
  double bottom = 0, top = 0;
  for (std::size_t p = st.n_free; p < st.n_free + st.n_bottom; ++p) bottom += st.z[p] + st.r[p];
  for (std::size_t p = st.n_free + st.n_bottom; p < st.size(); ++p) top += st.z[p] - st.r[p];
  return {bottom / static_cast<double>(std::max<std::size_t>(st.n_bottom, 1)),
          top / static_cast<double>(std::max<std::size_t>(st.n_top, 1))};
}
// Largest offset of the cell's mid-plane from the forcing centre [d] before run.json warns:
// half a grain moves each buffer by a quarter of its forcing width (2 d) relative to its wall.
constexpr double kMidPlaneTolerance = 0.5;

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  if (!f) throw InputError(fmt::format("{}: cannot open scene file", p.string()));
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

nlohmann::json mean_err(const MeanErr& m) { return {{"mean", m.mean}, {"stderr", m.err}}; }

bool all_finite(const State& s) {
  for (std::size_t p = 0; p < s.n_free; ++p)
    if (!std::isfinite(s.x[p]) || !std::isfinite(s.z[p]) || !std::isfinite(s.vx[p]) ||
        !std::isfinite(s.w[p]))
      return false;
  return std::isfinite(s.top_vz) && std::isfinite(s.top_vx) && std::isfinite(s.bottom_vx);
}

}  // namespace

DemJobResult run_dem_job(const DemJobOptions& opt) {
  if (opt.threads < 1) throw InputError(fmt::format("--threads = {}: must be >= 1", opt.threads));
  const bool resuming = !opt.resume.empty();
  std::optional<Checkpoint> ck;
  std::string scene_text, scene_name, scene_dir;
  std::vector<std::string> overrides = opt.overrides;
  if (resuming) {
    if (!opt.overrides.empty())
      throw InputError("--set cannot be combined with --resume (the trajectory must stay the same)");
    ck = read_checkpoint(opt.resume / kCheckpointFile);
    scene_text = ck->scene_text;
    scene_name = ck->scene_name;
    scene_dir = ck->scene_dir;
    overrides = ck->overrides;
  } else {
    if (opt.scene.empty()) throw InputError("no scene file given (or --resume DIR)");
    scene_text = read_text(opt.scene);
    scene_name = opt.scene.string();
    scene_dir = opt.scene.parent_path().string();
  }
  const std::filesystem::path out = opt.output.empty() ? opt.resume : opt.output;
  if (out.empty()) throw InputError("-o/--output: an output folder is required");

  ParamReader reader = ParamReader::from_string(scene_text, scene_name);
  for (const auto& o : overrides) reader.apply_override(o);
  const ShearCellScene sc = read_shear_cell_scene(reader, scene_dir);

  // The state: restored, read from a LAMMPS file, or prepared.
  State state;
  if (ck) state = ck->state;
  else if (!sc.lammps_data.empty()) {
    state = read_lammps_data(sc.lammps_data);
    if (sc.both_walls_normal) centre_between_walls(state);
    sort_for_locality(state);
  }
  else state = prepare_packing(sc);
  if (!(state.Lx >= kMinLx)) {
    if (!sc.lammps_data.empty())
      reader.fail("init.lammps_data", fmt::format("box length L_x = {:.4g} must be >= {} d", state.Lx, kMinLx));
    const long long n_min = static_cast<long long>(
        std::ceil(kMinLx * kPhiEstimate * 2 * sc.half_gap() / mean_grain_area(sc.polydispersity)));
    reader.fail(reader.has("cell.L_x") ? "cell.L_x" : "dem.N",
                fmt::format("gives a box L_x = {:.4g} d, below the minimum {} d (N >= {} for this H, Delta)",
                            state.Lx, kMinLx, n_min));
  }
  ContactParams contact = contact_params(sc);
  const double t_c = shortest_contact_time(state, contact);
  if (sc.dt > 0) {
    contact.n_c = t_c / sc.dt;
    if (contact.n_c < 10)
      reader.fail("dem.dt", fmt::format("must be <= t_c/10 = {:.4g} (t_c = {:.4g} of the stiffest pair at "
                                        "k_n/P = {:g}); Verlet is inaccurate or unstable beyond",
                                        t_c / 10, t_c, sc.kn_over_P));
  }
  const double dt = t_c / contact.n_c;

  // Schedule, in steps.
  const auto to_steps = [&](double t) { return static_cast<std::uint64_t>(std::llround(t / dt)); };
  std::uint64_t transient = static_cast<std::uint64_t>(std::ceil(sc.t_transient / dt - 1e-9));
  const std::uint64_t sample_steps = std::max<std::uint64_t>(1, to_steps(sc.sample_every));
  std::uint64_t total = 0;
  if (sc.steps > 0) {
    total = static_cast<std::uint64_t>(sc.steps);
    if (transient >= total)
      reader.fail("run.t_transient", fmt::format("must be shorter than run.steps * dt = {:.4g}",
                                                 static_cast<double>(total) * dt));
  } else {
    std::uint64_t avg = static_cast<std::uint64_t>(std::ceil(sc.t_average / dt - 1e-9));
    avg = (avg + sample_steps - 1) / sample_steps * sample_steps;
    total = transient + avg;
  }
  const std::uint64_t n_samples = (total - transient) / sample_steps;
  if (n_samples < static_cast<std::uint64_t>(sc.blocks))
    reader.fail("measure.blocks", fmt::format("must be <= the number of samples ({}) = averaging "
                                              "window / run.sample_every", n_samples));
  const std::uint64_t ckpt_steps = sc.checkpoint_every > 0 ? std::max<std::uint64_t>(1, to_steps(sc.checkpoint_every)) : 0;
  if (ck && (ck->total_steps != total || ck->transient_steps != transient))
    throw InputError(fmt::format("{}: checkpoint schedule does not match its scene", (opt.resume / kCheckpointFile).string()));

  reader.finish();
  // -------- validated: from here on output may be created --------
  io::ensure_directory(out);
  for (const char* f : {"profiles.csv", "profiles_blocks.csv", "run.json", "final.data", "profiles.png", "walls.csv"})
    std::filesystem::remove(out / f);

  System sys(std::move(state), contact, drive(sc), opt.threads);
  ProfileAccumulator acc;
  bool averaging = false;
  if (ck && ck->averaging) {
    acc = ProfileAccumulator::deserialize(ck->accumulator);
    averaging = true;
  }
  const State& st = sys.state();
  const std::uint64_t start_step = st.step;
  double wall_seconds = ck ? ck->wall_seconds : 0;
  double loop_seconds = 0;  // this process
  std::uint64_t loop_steps = 0;

  auto make_checkpoint = [&] {
    Checkpoint c;
    c.version = kVersion;
    c.scene_text = scene_text;
    c.scene_name = scene_name;
    c.scene_dir = scene_dir;
    c.overrides = overrides;
    c.state = sys.state();
    c.transient_steps = transient;
    c.total_steps = total;
    c.sample_steps = sample_steps;
    c.averaging = averaging;
    if (averaging) c.accumulator = acc.serialize();
    c.wall_seconds = wall_seconds;
    write_checkpoint(out / kCheckpointFile, c);
  };
  auto start_averaging = [&] {
    const WallSurfaces w = wall_surfaces(st, sc.amorphous_walls);
    // Slabs from the bottom wall's surface: the fixed wall's nominal -L, or, when the bottom wall
    // moves too, its surface on the bin grid through z = 0, so that the slabs are placed
    // symmetrically about the buffers' centre.
    const double z_lo = sc.both_walls_normal ? sc.bin * std::ceil(w.bottom / sc.bin) : -sc.half_gap();
    acc = ProfileAccumulator(z_lo, w.top, sc.bin, sc.blocks, n_samples);
    if (sc.wall_series) acc.keep_wall_series();
    averaging = true;
    State& ms = sys.mutable_state();  // the sums do not enter the dynamics
    ms.sum_top_fz = ms.sum_top_fx = ms.sum_bottom_fx = 0;
    ms.sum_steps = 0;
  };

  const bool show = opt.progress && ::isatty(STDERR_FILENO) == 1;
  auto last_print = std::chrono::steady_clock::now();
  SignalGuard guard;
  DemJobResult res;
  // Chunks end at every event (sample, checkpoint, end of transient) and at most every 2000
  // steps, so the progress line and the finiteness check run often enough.
  while (st.step < total) {
    if (!averaging && st.step >= transient) start_averaging();
    std::uint64_t next = std::min(total, st.step + 2000);
    if (st.step < transient) next = std::min(next, transient);
    else next = std::min(next, transient + ((st.step - transient) / sample_steps + 1) * sample_steps);
    if (ckpt_steps > 0) next = std::min(next, (st.step / ckpt_steps + 1) * ckpt_steps);
    if (opt.interrupt_at_step > st.step) next = std::min(next, opt.interrupt_at_step);
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t done = sys.advance(next - st.step, &g_signal);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    loop_seconds += secs;
    wall_seconds += secs;
    loop_steps += done;
    if (!all_finite(st))
      throw NumericalError(fmt::format("DEM state became non-finite by step {} (t = {:.4g}); "
                                       "lower dem.dt or raise dem.n_c", st.step,
                                       static_cast<double>(st.step) * dt));
    if (averaging && st.step > transient && (st.step - transient) % sample_steps == 0)
      acc.sample(sys);
    if (g_signal != 0 || (opt.interrupt_at_step > 0 && st.step == opt.interrupt_at_step)) {
      if (!averaging && st.step >= transient) start_averaging();
      make_checkpoint();
      if (show) std::fputs("\n", stderr);
      res.completed = false;
      res.signal = g_signal != 0 ? static_cast<int>(g_signal) : SIGINT;
      res.steps_done = st.step;
      return res;
    }
    if (ckpt_steps > 0 && st.step % ckpt_steps == 0 && st.step < total) make_checkpoint();
    if (opt.on_progress) opt.on_progress(st.step, total);
    if (show) {
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last_print).count() > 0.5 || st.step == total) {
        last_print = now;
        const double rate = loop_steps > 0 ? static_cast<double>(loop_steps) / loop_seconds : 0;
        const double eta = rate > 0 ? static_cast<double>(total - st.step) / rate : -1;
        std::fprintf(stderr, "\r[dem] %5.1f%%  t = %.5g  %.0f steps/s  ETA %s   ",
                     100.0 * static_cast<double>(st.step) / static_cast<double>(total),
                     static_cast<double>(st.step) * dt, rate, format_duration(eta).c_str());
        std::fflush(stderr);
      }
    }
  }
  if (show) std::fputs("\n", stderr);
  if (!averaging) start_averaging();

  // -------- results --------
  const Profiles pr = acc.result();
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
    const double ry = std::hypot(pr.sigma_xz[k].err / pr.sigma_xz[k].mean,
                                 pr.sigma_zz[k].err / pr.sigma_zz[k].mean);
    c[10].push_back(Y);
    c[11].push_back(std::fabs(Y) * ry);
  }
  t.add("z", c_z);
  const char* names[12] = {"phi", "phi_err", "u_x", "u_x_err", "sigma_zz", "sigma_zz_err",
                           "sigma_xz", "sigma_xz_err", "sigma_xx", "sigma_xx_err", "Y", "Y_err"};
  for (int a = 0; a < 12; ++a) t.add(names[a], c[a]);
  const std::string comment = fmt::format(
      "nlrheo dem {} ({}): time-averaged profiles of the 2D shear cell\n"
      "units: d = rho = 1, stress in P, velocity in sqrt(P/rho); z = slab centre, slab width {} d\n"
      "phi: exact disk area in the slab; u_x: area(mass)-weighted; sigma = kinetic + contact "
      "(contact virial spread along the centre-to-centre branch line), compressive positive, so "
      "sigma_xz < 0 when the top wall moves +x\n"
      "Y = |sigma_xz| / (mu_c sigma_zz), mu_c = {}; *_err: standard error from {} block averages "
      "of {} samples",
      kVersion, kGitRevision, sc.bin, sc.mu_c, sc.blocks, pr.samples);
  io::write_file_atomic(out / "profiles.csv", t.to_text(comment));
  {
    // The block means behind the *_err columns, for u_x: the calibration needs them for errors
    // that a mean error per bin cannot give (the common-mode drift of a creeping plug moves
    // every bin of a block together; a block bootstrap of fitted lengths).
    io::CsvTable tb;
    tb.add("z", c_z);
    const auto blocks = acc.block_u_x();
    for (std::size_t b = 0; b < blocks.size(); ++b) tb.add(fmt::format("u_x_block{}", b), blocks[b]);
    io::write_file_atomic(
        out / "profiles_blocks.csv",
        tb.to_text(fmt::format("nlrheo dem {} ({}): u_x per averaging block (area-weighted, as u_x in "
                               "profiles.csv, whose u_x and u_x_err are the mean and standard error "
                               "of these columns); {} blocks of {} time units, slabs of {} d",
                               kVersion, kGitRevision, sc.blocks,
                               static_cast<double>(total - transient) * dt / sc.blocks, sc.bin)));
  }

  if (acc.keeps_wall_series()) {
    const auto& v = acc.wall_series();
    constexpr std::size_t m = ProfileAccumulator::kSeries;
    std::vector<double> col[m];
    for (std::size_t k = 0; k + m <= v.size(); k += m) {
      col[0].push_back(v[k] * dt);
      for (std::size_t a = 1; a < m; ++a) col[a].push_back(v[k + a]);
    }
    io::CsvTable tw;
    const char* wn[m] = {"t", "shear_stress_top", "normal_stress_top", "shear_stress_bottom",
                         "normal_stress_bottom", "z_top", "z_bottom"};
    for (std::size_t a = 0; a < m; ++a) tw.add(wn[a], col[a]);
    io::write_file_atomic(
        out / "walls.csv",
        tw.to_text(fmt::format(
            "nlrheo dem {} ({}): the wall stresses at every sample of the averaging window\n"
            "t: time (d sqrt(rho/P)); stresses in P from the contact forces on each wall per length "
            "L_x: shear > 0 when the top wall moves +x (as run.json's walls.shear_stress_*, whose "
            "means they are), normal > 0 compressive; z_top, z_bottom: mean z of each wall's grain "
            "centres [d]", kVersion, kGitRevision)));
  }

  const double lx = st.Lx;
  const WallSurfaces surfaces = wall_surfaces(st, sc.amorphous_walls);
  const double bottom_surface = surfaces.bottom, top_surface = surfaces.top;
  nlohmann::json j;
  j["status"] = "completed";
  j["program"] = {{"name", "nlrheo dem"}, {"version", kVersion}, {"git_revision", kGitRevision}};
  j["scene_file"] = scene_name;
  j["overrides"] = overrides;
  j["scene"] = reader.resolved();
  j["seed"] = sc.seed;
  j["grains"] = {{"free", st.n_free}, {"bottom_wall", st.n_bottom}, {"top_wall", st.n_top}};
  j["L_x"] = lx;
  j["initial_state"] = !sc.lammps_data.empty() ? "lammps_data" : "prepared packing";
  j["time_step"] = {{"dt", dt}, {"t_c_min", t_c}, {"n_c", contact.n_c}};
  j["steps"] = {{"done", st.step}, {"total", total}, {"resumed_from", ck ? start_step : 0}};
  j["transient"] = {{"steps", transient}, {"time", static_cast<double>(transient) * dt}};
  j["averaging"] = {{"steps", total - transient},
                    {"time", static_cast<double>(total - transient) * dt},
                    {"sample_every_steps", sample_steps},
                    {"samples", pr.samples},
                    {"blocks", sc.blocks}};
  j["walls"] = {{"mode", sc.mode == WallMode::kVelocity ? "velocity" : "stress"},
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
    std::fprintf(stderr, "nlrheo: warning: %s\n", why.c_str());
  }
  if (acc.keeps_wall_series())
    j["walls"]["series"] = {{"file", "walls.csv"}, {"rows", acc.wall_series().size() / ProfileAccumulator::kSeries}};
  if (sc.mode == WallMode::kVelocity) {
    j["walls"]["U_w"] = sc.U_w;
  } else {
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
          S += 1; Sz += pr.z[k]; Szz += pr.z[k] * pr.z[k]; Su += ub[k]; Szu += pr.z[k] * ub[k];
        }
      const double D = S * Szz - Sz * Sz;
      if (S >= 2 && D > 0) slopes.push_back((S * Szu - Sz * Su) / D);
    }
    double m = 0, q = 0;
    for (double v : slopes) m += v;
    if (!slopes.empty()) m /= static_cast<double>(slopes.size());
    for (double v : slopes) q += (v - m) * (v - m);
    const double nb = static_cast<double>(slopes.size());
    j["bulk_shear_rate"] = {
        {"mean", m},
        {"stderr", nb > 1 ? std::sqrt(q / (nb - 1) / nb) : 0.0},
        {"per_block", slopes},
        {"block_time", static_cast<double>(total - transient) * dt / sc.blocks},
        {"note", "slope of u_x over |z| < H/2 [1/time], one per averaging block"}};
  }
  const double grains = static_cast<double>(st.size());
  j["performance"] = {
      {"threads", sys.threads()},
      {"kernel_isa", kernel_isa()},  // speed only: every instruction set gives the same bits
      {"stepping_seconds_this_process", loop_seconds},
      {"steps_this_process", loop_steps},
      {"particle_steps_per_second",
       loop_seconds > 0 ? grains * static_cast<double>(loop_steps) / loop_seconds : 0.0},
      {"note", "particles = free + wall grains (as LAMMPS counts atoms); stepping loop only"}};
  // Where each thread's stepping time went (this process; waiting = loop - the three parts).
  nlohmann::json phases = nlohmann::json::array();
  for (const auto& pt : sys.phase_times())
    phases.push_back({{"pairs", pt.pairs}, {"end", pt.end}, {"rebuild", pt.rebuild}, {"loop", pt.total}});
  j["performance"]["thread_seconds"] = phases;
  make_checkpoint();
  io::write_file_atomic(out / "final.data",
                        lammps_data_text(st, fmt::format("nlrheo dem final state, step {}", st.step)));
  if (opt.plot) {
    const io::PlotResult plot = io::run_plot("dem_profiles", {(out / "profiles.csv").string(), (out / "profiles.png").string()});
    const std::string why = plot.ok ? std::string() : plot.message;
    if (!why.empty()) {
      j["plot_warning"] = why;
      std::fprintf(stderr, "nlrheo: warning: %s\n", why.c_str());
    }
  }
  io::write_file_atomic(out / "run.json", io::to_json_text(j));
  res.completed = true;
  res.steps_done = st.step;
  res.summary = j;
  return res;
}

}  // namespace nlrheo::dem
