#include "nlrheo/dem/job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iterator>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include "incline_outputs.hpp"
#include "job_outputs.hpp"
#include "job_schedule.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/dem/checkpoint.hpp"
#include "nlrheo/dem/incline.hpp"
#include "nlrheo/dem/lammps_data.hpp"
#include "nlrheo/dem/measure.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"

// run_dem_job: the scene (or checkpoint) read and validated, the stepping loop with its samples,
// checkpoints and progress reports, then the outputs (job_outputs.cpp). The schedule in steps is
// job_schedule.cpp's. Nothing here prints: progress and warnings go to the caller's callbacks.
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
  static inline struct sigaction old_int_ { }, old_term_{}; };

// Minimum period: the min-image convention needs L_x > 2 (2 r_max + skin) = 3 d.
constexpr double kMinLx = 3.0;

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p);
  if (!f) throw InputError(fmt::format("{}: cannot open scene file", p.string()));
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

bool all_finite(const State& s) {
  for (std::size_t p = 0; p < s.n_free; ++p)
    if (!std::isfinite(s.x[p]) || !std::isfinite(s.z[p]) || !std::isfinite(s.vx[p]) || !std::isfinite(s.w[p]))
      return false;
  return std::isfinite(s.top_vz) && std::isfinite(s.top_vx) && std::isfinite(s.bottom_vx);
}

// The scene of a job: from its file and --set, or as a checkpoint recorded it.
struct JobInput {
  std::optional<Checkpoint> ck;
  std::string scene_text, scene_name, scene_dir;
  std::vector<std::string> overrides;
};

JobInput read_input(const DemJobOptions& opt) {
  JobInput in;
  in.overrides = opt.overrides;
  if (!opt.resume.empty()) {
    if (!opt.overrides.empty())
      throw InputError("--set cannot be combined with --resume (the trajectory must stay the same)");
    in.ck = read_checkpoint(opt.resume / kCheckpointFile);
    in.scene_text = in.ck->scene_text;
    in.scene_name = in.ck->scene_name;
    in.scene_dir = in.ck->scene_dir;
    in.overrides = in.ck->overrides;
  } else {
    if (opt.scene.empty()) throw InputError("no scene file given (or --resume DIR)");
    in.scene_text = read_text(opt.scene);
    in.scene_name = opt.scene.string();
    in.scene_dir = opt.scene.parent_path().string();
  }
  return in;
}

// The state: restored, read from a LAMMPS file, or prepared; its box checked.
State initial_state(const ShearCellScene& sc, const std::optional<InclineScene>& inc,
                    const std::optional<Checkpoint>& ck, const ParamReader& reader) {
  State state;
  if (ck) state = ck->state;
  else if (inc) return prepare_incline_packing(*inc);  // L_x validated by the incline's reader
  else if (!sc.lammps_data.empty()) {
    state = read_lammps_data(sc.lammps_data);
    if (sc.both_walls_normal) centre_between_walls(state);
    sort_for_locality(state);
  } else state = prepare_packing(sc);
  if (!(state.Lx >= kMinLx)) {
    if (!sc.lammps_data.empty())
      reader.fail("init.lammps_data",
                  fmt::format("box length L_x = {:.4g} must be >= {} d", state.Lx, kMinLx));
    const long long n_min = static_cast<long long>(
        std::ceil(kMinLx * kPhiEstimate * 2 * sc.half_gap() / mean_grain_area(sc.polydispersity)));
    reader.fail(reader.has("cell.L_x") ? "cell.L_x" : "dem.N",
                fmt::format("gives a box L_x = {:.4g} d, below the minimum {} d (N >= {} for this H, Delta)",
                            state.Lx, kMinLx, n_min));
  }
  return state;
}

}  // namespace

DemJobResult run_dem_job(const DemJobOptions& opt) {
  if (opt.threads < 1) throw InputError(fmt::format("--threads = {}: must be >= 1", opt.threads));
  JobInput in = read_input(opt);
  const std::optional<Checkpoint>& ck = in.ck;
  const std::filesystem::path out = opt.output.empty() ? opt.resume : opt.output;
  if (out.empty()) throw InputError("-o/--output: an output folder is required");

  ParamReader reader = ParamReader::from_string(in.scene_text, in.scene_name);
  for (const auto& o : in.overrides) reader.apply_override(o);
  // The geometry ([scene] geometry): the shear cell, or the incline, which describes its grains,
  // base, run and measurements in the shear cell's terms (incline.hpp) and adds gravity.
  std::optional<InclineScene> inc;
  if (scene_is_incline(reader)) inc = read_incline_scene(reader);
  const ShearCellScene sc = inc ? inc->grains : read_shear_cell_scene(reader, in.scene_dir);
  State state = initial_state(sc, inc, ck, reader);
  const detail::JobSchedule plan = detail::plan_schedule(sc, state, reader);
  const double dt = plan.dt;
  const std::uint64_t transient = plan.transient, total = plan.total;
  const std::uint64_t sample_steps = plan.sample_steps, ckpt_steps = plan.checkpoint_steps;
  if (ck && (ck->total_steps != total || ck->transient_steps != transient))
    throw InputError(fmt::format("{}: checkpoint schedule does not match its scene",
                                 (opt.resume / kCheckpointFile).string()));

  // The incline: steps at theta_start, and the stop test's window inside the averaging window.
  const std::uint64_t start_steps = inc ? static_cast<std::uint64_t>(std::ceil(inc->t_start / dt - 1e-9)) : 0;
  if (inc && static_cast<double>(total - transient) * dt < inc->stop_time - 1e-9)
    reader.fail("incline.stop_time", fmt::format("must be <= the averaging window ({:.4g})",
                                                 static_cast<double>(total - transient) * dt));
  reader.finish();
  // -------- validated: from here on output may be created --------
  io::ensure_directory(out);
  for (const char* f :
       {"profiles.csv", "profiles_blocks.csv", "run.json", "final.data", "profiles.png", "walls.csv"})
    std::filesystem::remove(out / f);

  System sys(std::move(state), plan.contact, drive(sc), opt.threads);
  ProfileAccumulator acc;
  InclineMonitor monitor;
  bool averaging = false;
  if (ck && ck->averaging) {
    acc = ProfileAccumulator::deserialize(ck->accumulator);
    if (inc) monitor = InclineMonitor::deserialize(ck->geometry_state);
    averaging = true;
  }
  const State& st = sys.state();
  // Gravity (incline): at theta_start for the first start_steps, then at theta. A restored
  // state's forces already hold the load of its step, and a change of angle takes effect from
  // the end of the next step, so that a resumed run steps as the uninterrupted one.
  double theta_now = 0;
  auto set_gravity = [&](bool recompute) {
    const double th = st.step < start_steps ? inc->theta_start : inc->theta;
    if (!recompute && th == theta_now) return;
    theta_now = th;
    GravityLoad g = gravity_load(st, th);
    sys.set_external_load(std::move(g.fx), std::move(g.fz), std::move(g.tq), recompute);
  };
  if (inc) set_gravity(!ck);
  const std::uint64_t start_step = st.step;
  double wall_seconds = ck ? ck->wall_seconds : 0;
  double loop_seconds = 0;  // this process
  std::uint64_t loop_steps = 0;

  auto make_checkpoint = [&] {
    Checkpoint c;
    c.version = kVersion;
    c.scene_text = in.scene_text;
    c.scene_name = in.scene_name;
    c.scene_dir = in.scene_dir;
    c.overrides = in.overrides;
    c.state = sys.state();
    c.transient_steps = transient;
    c.total_steps = total;
    c.sample_steps = sample_steps;
    c.averaging = averaging;
    if (averaging) c.accumulator = acc.serialize();
    if (averaging && inc) c.geometry_state = monitor.serialize();
    c.wall_seconds = wall_seconds;
    write_checkpoint(out / kCheckpointFile, c);
  };
  auto start_averaging = [&] {
    const detail::WallSurfaces w = detail::wall_surfaces(st, sc.amorphous_walls);
    // Slabs from the bottom wall's surface: the fixed wall's nominal -L, or, when the bottom wall
    // moves too, its surface on the bin grid through z = 0, so that the slabs are placed
    // symmetrically about the buffers' centre.
    double z_lo = sc.both_walls_normal ? sc.bin * std::ceil(w.bottom / sc.bin) : -sc.half_gap();
    double z_hi = w.top;
    if (inc) {
      // From the base surface (z = 0) to 1 d above the highest grain, but no higher than twice
      // the nominal thickness: a grain thrown up at that moment would only add empty slabs.
      z_lo = 0;
      z_hi = 0;
      for (std::size_t p = 0; p < st.n_free; ++p) z_hi = std::max(z_hi, st.z[p] + st.r[p]);
      z_hi = std::min(z_hi + 1, 2 * inc->h + 2);
      monitor = InclineMonitor(inc->stop_ke, sc.blocks, plan.n_samples, mean_grain_area(sc.polydispersity));
    }
    acc = ProfileAccumulator(z_lo, z_hi, sc.bin, sc.blocks, plan.n_samples);
    if (sc.wall_series) acc.keep_wall_series();
    averaging = true;
    State& ms = sys.mutable_state();  // the sums do not enter the dynamics
    ms.sum_top_fz = ms.sum_top_fx = ms.sum_bottom_fx = 0;
    ms.sum_steps = 0;
  };
  auto report = [&](bool finished) {
    if (!opt.progress || !opt.on_status) return;
    DemProgress p;
    p.step = st.step;
    p.total = total;
    p.time = static_cast<double>(st.step) * dt;
    p.steps_per_second = loop_steps > 0 ? static_cast<double>(loop_steps) / loop_seconds : 0;
    p.finished = finished;
    opt.on_status(p);
  };
  auto warn = [&](const std::string& why) {
    if (opt.on_warning) opt.on_warning(why);
  };

  SignalGuard guard;
  DemJobResult res;
  // Chunks end at every event (sample, checkpoint, end of transient) and at most every 2000
  // steps, so the progress reports and the finiteness check come often enough.
  while (st.step < total) {
    if (!averaging && st.step >= transient) start_averaging();
    std::uint64_t next = std::min(total, st.step + 2000);
    if (st.step < transient) next = std::min(next, transient);
    else next = std::min(next, transient + ((st.step - transient) / sample_steps + 1) * sample_steps);
    if (ckpt_steps > 0) next = std::min(next, (st.step / ckpt_steps + 1) * ckpt_steps);
    if (opt.interrupt_at_step > st.step) next = std::min(next, opt.interrupt_at_step);
    if (inc) {
      if (st.step < start_steps) next = std::min(next, start_steps);
      set_gravity(false);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t done = sys.advance(next - st.step, &g_signal);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    loop_seconds += secs;
    wall_seconds += secs;
    loop_steps += done;
    if (!all_finite(st))
      throw NumericalError(
          fmt::format("DEM state became non-finite by step {} (t = {:.4g}); "
                      "lower dem.dt or raise dem.n_c",
                      st.step, static_cast<double>(st.step) * dt));
    if (averaging && st.step > transient && (st.step - transient) % sample_steps == 0) {
      acc.sample(sys);
      if (inc) monitor.sample(sys, static_cast<double>(st.step) * dt);
    }
    if (g_signal != 0 || (opt.interrupt_at_step > 0 && st.step == opt.interrupt_at_step)) {
      if (!averaging && st.step >= transient) start_averaging();
      make_checkpoint();
      report(true);
      res.completed = false;
      res.signal = g_signal != 0 ? static_cast<int>(g_signal) : SIGINT;
      res.steps_done = st.step;
      return res;
    }
    if (ckpt_steps > 0 && st.step % ckpt_steps == 0 && st.step < total) make_checkpoint();
    if (opt.on_progress) opt.on_progress(st.step, total);
    report(false);
  }
  report(true);
  if (!averaging) start_averaging();

  // -------- results --------
  const Profiles pr = acc.result();
  std::optional<detail::ProfileExtras> extras;
  if (inc) extras = detail::incline_profile_extras(acc, pr, *inc);
  nlohmann::json csv_files =
      detail::write_profile_tables(out, acc, pr, sc, plan, extras ? &*extras : nullptr);
  if (const std::string walls = detail::write_wall_series(out, acc, dt); !walls.empty())
    csv_files["walls.csv"] = walls;
  const detail::RunFacts facts{sc, in.scene_name,  in.overrides, reader.resolved(), plan,      sys, acc,
                               pr, ck.has_value(), start_step,   loop_seconds,      loop_steps};
  nlohmann::json j = detail::run_summary(facts, warn);
  j["csv_files"] = csv_files;  // what each table holds (docs/outputs.md#dem)
  if (inc) {
    j["geometry"] = "incline";
    j["incline"] = detail::incline_summary(*inc, acc, pr, monitor, static_cast<double>(st.step) * dt);
  }
  make_checkpoint();
  io::write_file_atomic(out / "final.data",
                        lammps_data_text(st, fmt::format("nlrheo dem final state, step {}", st.step)));
  if (opt.plot) {
    const io::PlotResult plot =
        io::run_plot("dem_profiles", {(out / "profiles.csv").string(), (out / "profiles.png").string()});
    const std::string why = plot.ok ? std::string() : plot.message;
    if (!why.empty()) {
      j["plot_warning"] = why;
      warn(why);
    }
  }
  io::write_file_atomic(out / "run.json", io::to_json_text(j));
  res.completed = true;
  res.steps_done = st.step;
  res.summary = j;
  return res;
}

}  // namespace nlrheo::dem
