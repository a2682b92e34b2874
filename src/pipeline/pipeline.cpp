// `nlrheo pipeline`: the stages of include/nlrheo/pipeline/pipeline.hpp.
#include "nlrheo/pipeline/pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <ostream>
#include <thread>

#include <fmt/format.h>

#include "nlrheo/calibration/ngf_fit.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/dem/incline.hpp"
#include "nlrheo/dem/job.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/estimators/calibration_run.hpp"
#include "nlrheo/estimators/ngf_estimates.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/pipeline/joint_calibration.hpp"
#include "nlrheo/pipeline/predict_incline.hpp"
#include "nlrheo/pipeline/report.hpp"

namespace nlrheo::pipeline {

namespace fs = std::filesystem;

namespace {

// ---- stage 1: plan ----------------------------------------------------------------------------

enum class RunState { Pending, Resume, Reuse };

struct PlannedRun {
  const CampaignGroup* group = nullptr;
  const CampaignRun* run = nullptr;
  fs::path dir;
  fs::path scene_path;  ///< what the DEM job reads
  nlohmann::json resolved;
  RunState state = RunState::Pending;
  double cost = 0;  ///< estimated particle-steps: the order of the DEM stage and the weight of its progress
};

// Particle-steps a run will take: N (t_transient + t_average) / dt, dt = t_c / n_c for the
// lightest pair (dem/system.hpp), or the scene's dt or step count. A weight, not a prediction.
double estimated_cost(const dem::ShearCellScene& s) {
  if (s.steps > 0) return static_cast<double>(s.N) * static_cast<double>(s.steps);
  const double dt = s.dt > 0 ? s.dt : dem::lightest_pair_contact_time(s) / s.n_c;
  return static_cast<double>(s.N) * (s.t_transient + s.t_average) / dt;
}

nlohmann::json resolve_scene(const CampaignGroup& g, const CampaignRun& r, double& cost) {
  ParamReader reader = ParamReader::from_string(g.scene_text, g.scene_name);
  for (const auto& o : r.overrides) reader.apply_override(o);
  try {
    cost = estimated_cost(dem::read_dem_scene(reader, g.scene_dir));
  } catch (const InputError& e) {
    throw InputError(fmt::format("group {} run {}: {}", g.name, r.name, e.what()));
  }
  return reader.resolved();
}

// True when `key` ("section.key") may be absent on one side only because it was added after the
// run was made, and the other side gives it the value such runs had (dem::kKeysAddedLater).
bool absent_means(const std::string& key, const nlohmann::json& value) {
  for (const auto& k : dem::kKeysAddedLater)
    if (key == k.key && value.is_number() && value.get<double>() == k.value) return true;
  return false;
}

// First key where two resolved scenes differ, "section.key: a -> b".
std::string first_difference(const nlohmann::json& a, const nlohmann::json& b,
                             const std::string& prefix = "") {
  if (a.is_object() && b.is_object()) {
    for (const auto& [k, v] : a.items()) {
      if (!b.contains(k)) {
        if (absent_means(prefix + k, v)) continue;
        return fmt::format("{}{}: {} -> (absent)", prefix, k, v.dump());
      }
      const std::string d = first_difference(v, b.at(k), prefix + k + ".");
      if (!d.empty()) return d;
    }
    for (const auto& [k, v] : b.items())
      if (!a.contains(k) && !absent_means(prefix + k, v))
        return fmt::format("{}{}: (absent) -> {}", prefix, k, v.dump());
    return {};
  }
  if (a == b) return {};
  return fmt::format("{}: {} -> {}", prefix.empty() ? "scene" : prefix.substr(0, prefix.size() - 1), a.dump(),
                     b.dump());
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  try {
    return nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: not readable JSON ({})", p.string(), e.what()));
  }
}

std::vector<PlannedRun> plan(const Campaign& c, const fs::path& out) {
  std::vector<PlannedRun> runs;
  for (const auto& g : c.groups)
    for (const auto& r : g.runs) {
      PlannedRun p;
      p.group = &g;
      p.run = &r;
      p.dir = out / g.name / r.name;
      p.resolved = resolve_scene(g, r, p.cost);
      const bool embedded = g.scene.rfind("embedded:", 0) == 0;
      p.scene_path = embedded ? out / g.name / "scene.toml" : fs::path(g.scene_name);
      const fs::path run_json = p.dir / "run.json";
      if (fs::exists(run_json)) {
        const nlohmann::json j = read_json(run_json);
        if (j.value("status", "") == "completed") {
          const std::string d = first_difference(j.value("scene", nlohmann::json::object()), p.resolved);
          if (!d.empty())
            throw InputError(
                fmt::format("{}: holds a completed run of a different scene ({}); remove the folder "
                            "or choose another -o (nothing was changed)",
                            p.dir.string(), d));
          p.state = RunState::Reuse;
        }
      }
      if (p.state != RunState::Reuse && fs::exists(p.dir / "checkpoint.bin")) p.state = RunState::Resume;
      runs.push_back(std::move(p));
    }
  return runs;
}

/// A word for a POSIX shell: single-quoted, any ' inside closed, escaped and reopened.
std::string shell_quote(const std::string& w) {
  std::string q = "'";
  for (char c : w) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// jobs.txt: the DEM command of every run still to do, absolute paths, one per line. The lines
/// run the same job the DEM stage would (same scene, same overrides, same folder), so the run
/// folders are the same bit for bit (--threads changes only the speed).
/// Longest runs first, as the DEM stage orders them.
std::string job_lines(const std::vector<PlannedRun>& planned, const std::string& program) {
  std::vector<const PlannedRun*> runs;
  for (const auto& p : planned) runs.push_back(&p);
  std::stable_sort(runs.begin(), runs.end(),
                   [](const PlannedRun* a, const PlannedRun* b) { return a->cost > b->cost; });
  std::string out;
  for (const PlannedRun* q : runs) {
    const PlannedRun& p = *q;
    if (p.state == RunState::Reuse) continue;
    const std::string dir = shell_quote(fs::absolute(p.dir).lexically_normal().string());
    if (p.state == RunState::Resume) {
      out += fmt::format("{} dem --resume {}\n", shell_quote(program), dir);
      continue;
    }
    std::string line = fmt::format("{} dem {}", shell_quote(program),
                                   shell_quote(fs::absolute(p.scene_path).lexically_normal().string()));
    for (const auto& o : p.run->overrides) line += " --set " + shell_quote(o);
    out += line + " -o " + dir + "\n";
  }
  return out;
}

// ---- stage 2: DEM runs, `jobs` at a time ------------------------------------------------------

struct Progress {
  std::mutex m;
  std::vector<double> fraction;  // per planned run, 0..1
};

std::string format_seconds(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return "?";
  const long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

struct DemStageResult {
  int done = 0;
  int signal = 0;
};

DemStageResult run_dem_stage(std::vector<PlannedRun>& runs, int jobs, bool plot, std::ostream* log,
                             double progress_every) {
  // Longest first: with runs of very different cost, `jobs` workers then finish together.
  std::vector<std::size_t> todo;
  for (std::size_t k = 0; k < runs.size(); ++k)
    if (runs[k].state != RunState::Reuse) todo.push_back(k);
  std::stable_sort(todo.begin(), todo.end(),
                   [&](std::size_t a, std::size_t b) { return runs[a].cost > runs[b].cost; });
  double cost_todo = 0;
  for (std::size_t k : todo) cost_todo += runs[k].cost;
  DemStageResult out;
  if (todo.empty()) return out;
  if (jobs <= 0) jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  jobs = std::min<int>(jobs, static_cast<int>(todo.size()));

  Progress progress;
  progress.fraction.assign(runs.size(), 0.0);
  std::atomic<std::size_t> next{0};
  std::atomic<int> signal{0}, done{0};
  std::mutex log_m, err_m;
  std::exception_ptr error;  // guarded by err_m
  std::atomic<bool> failed{false};
  std::condition_variable finished_cv;
  std::mutex finished_m;
  int workers_left = jobs;
  const auto t_start = std::chrono::steady_clock::now();
  auto say = [&](const std::string& s) {
    if (!log) return;
    std::lock_guard lock(log_m);
    *log << s << std::endl;
  };
  say(fmt::format("pipeline: {} DEM run(s) to do, {} at a time", todo.size(), jobs));

  auto worker = [&] {
    for (;;) {
      if (signal.load() != 0 || failed.load()) break;
      const std::size_t i = next.fetch_add(1);
      if (i >= todo.size()) break;
      PlannedRun& p = runs[todo[i]];
      const std::string label = fmt::format("{}/{}", p.group->name, p.run->name);
      dem::DemJobOptions o;
      if (p.state == RunState::Resume) {
        o.resume = p.dir;
      } else {
        o.scene = p.scene_path;
        o.overrides = p.run->overrides;
        o.output = p.dir;
      }
      o.progress = false;
      o.plot = plot;
      o.on_warning = [&say, label](const std::string& w) {
        say(fmt::format("pipeline: {}: warning: {}", label, w));
      };
      const std::size_t slot = todo[i];
      o.on_progress = [&progress, slot](std::uint64_t d, std::uint64_t t) {
        std::lock_guard lock(progress.m);
        progress.fraction[slot] = t > 0 ? static_cast<double>(d) / static_cast<double>(t) : 1.0;
      };
      say(fmt::format("pipeline: start {}{}", label,
                      p.state == RunState::Resume ? " (resuming from its checkpoint)" : ""));
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const dem::DemJobResult r = dem::run_dem_job(o);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!r.completed) {
          signal = r.signal;
          say(fmt::format("pipeline: {} interrupted at step {} (checkpoint written)", label, r.steps_done));
          continue;
        }
        {
          std::lock_guard lock(progress.m);
          progress.fraction[slot] = 1.0;
        }
        ++done;
        const double rate = r.summary.value("/performance/particle_steps_per_second"_json_pointer, 0.0);
        say(fmt::format("pipeline: done  {}: {} steps in {} ({:.3g} particle-steps/s) [{}/{}]", label,
                        r.steps_done, format_seconds(secs), rate, done.load(), todo.size()));
      } catch (...) {
        std::lock_guard lock(err_m);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
    std::lock_guard lock(finished_m);
    --workers_left;
    finished_cv.notify_all();
  };

  std::vector<std::thread> threads;
  for (int k = 0; k < jobs; ++k) threads.emplace_back(worker);
  // Progress line every progress_every seconds: the fraction of the estimated particle-steps done, ETA.
  {
    std::unique_lock lock(finished_m);
    while (workers_left > 0) {
      if (finished_cv.wait_for(lock, std::chrono::duration<double>(progress_every),
                               [&] { return workers_left == 0; }))
        break;
      double f = 0;  // of the estimated particle-steps to do
      {
        std::lock_guard pl(progress.m);
        for (std::size_t k : todo) f += progress.fraction[k] * runs[k].cost;
      }
      f = cost_todo > 0 ? f / cost_todo : 0;
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      say(fmt::format("pipeline: DEM {:5.1f}%  ({} of {} runs done)  elapsed {}  ETA {}", 100 * f,
                      done.load(), todo.size(), format_seconds(el),
                      f > 0.01 ? format_seconds(el * (1 - f) / f) : "?"));
    }
  }
  for (auto& t : threads) t.join();
  if (error) std::rethrow_exception(error);
  out.done = done.load();
  out.signal = signal.load();
  return out;
}

// ---- stage 3: calibration ---------------------------------------------------------------------

/// `law_source`: the calibration of the group named by g.rheology_from (its mu(I) fit and
/// covariance become this group's given law), nullptr when the group fits mu(I) itself.
Calibration calibrate_group(const CampaignGroup& g, const std::vector<PlannedRun>& runs, const fs::path& out,
                            bool plot, const Calibration* law_source, std::vector<std::string>& warnings) {
  std::vector<fs::path> inputs;
  for (const auto& p : runs)
    if (p.group == &g) inputs.push_back(p.dir);
  CalibrationOptions o;
  o.steps.fixed_alpha = g.fixed_alpha;
  if (g.mu_only) {  // runs that all flow (uniform shear): every one is a point of mu(I)
    o.mu_only = true, o.nonlinear = false, o.bulk_creep = false;
    o.steps.all_flowing = true;
  }
  if (law_source) {
    const calibration::MuFit& f = law_source->steps.mu_fit;
    o.steps.given_law = PowerLaw{f.mu_c.value, f.b.value, f.alpha.value};
    o.steps.given_law_covariance = f.covariance;
    o.steps.given_law_source = fmt::format("group {}", g.rheology_from);
  }
  o.nonlinear_parameters = g.nonlinear_fit_all ? NonlinearFitParameters::All : NonlinearFitParameters::Nu;
  o.wall_exclusion = g.wall_exclusion;
  o.window_scan = g.window_scan;
  o.creep_mu_c_scan = g.creep_mu_c_scan;
  // The published calibration, when the campaign gives one, is a second start of the non-local
  // fit (only a start: the lower chi2 on this campaign's profiles decides).
  if (g.paper)
    o.extra_starts.push_back(Rheology{PowerLaw{g.paper->mu_c, g.paper->b, g.paper->alpha}, g.paper->nu});
  Calibration c = run_calibration(calibration::read_profile_inputs(inputs), o);
  nlohmann::json ngf;
  if (g.model == "both") {
    // NGF (issue 17): mu_s, b from the mu(I) fit with alpha = 1, A by the estimators of nu with
    // NGF as their model, exactly as `nlrheo calibrate --model both` (estimators/ngf_estimates.hpp).
    ngf = calibrate_ngf(c.profiles, o);
    c.json["ngf"] = ngf;
    c.json["options"]["model"] = "both";
  }
  for (auto& w : write_calibration(out / g.name / "calibration", c, plot)) warnings.push_back(std::move(w));
  if (!ngf.is_null() && ngf["A"]["value"].is_number())
    io::write_file_atomic(
        out / g.name / "calibration" / "rheology_ngf.toml",
        calibration::ngf_rheology_toml(
            ngf, fmt::format("nlrheo pipeline {} ({}): NGF, group {}", kVersion, kGitRevision, g.name)));
  else if (!ngf.is_null())
    warnings.push_back(fmt::format("{}: NGF: no profile usable for A; no rheology_ngf.toml", g.name));
  for (const auto& w : c.json["warnings"])
    warnings.push_back(fmt::format("{}: {}", g.name, w.get<std::string>()));
  return c;
}

// A study group (calibrate = false): one row per run from its run.json.
nlohmann::json study_rows(const CampaignGroup& g, const std::vector<PlannedRun>& runs) {
  if (g.incline) {
    std::vector<std::pair<std::string, fs::path>> dirs;
    for (const auto& p : runs)
      if (p.group == &g) dirs.emplace_back(p.run->name, p.dir);
    return incline_study(g, dirs);
  }
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& p : runs) {
    if (p.group != &g) continue;
    const nlohmann::json j = read_json(p.dir / "run.json");
    const auto& w = j.at("walls");
    const double st = std::fabs(w.at("shear_stress_top").at("mean").get<double>());
    const double sb = std::fabs(w.at("shear_stress_bottom").at("mean").get<double>());
    const double est = w.at("shear_stress_top").at("stderr").get<double>();
    const double esb = w.at("shear_stress_bottom").at("stderr").get<double>();
    const double P = w.at("normal_stress_top").at("mean").get<double>();
    const double eP = w.at("normal_stress_top").at("stderr").get<double>();
    const double tau = 0.5 * (st + sb), etau = 0.5 * std::hypot(est, esb);
    const double gd = std::fabs(j.at("bulk_shear_rate").at("mean").get<double>());
    const double egd = j.at("bulk_shear_rate").at("stderr").get<double>();
    const double mu = tau / P, emu = mu * std::hypot(etau / tau, eP / P);
    const double I = gd / std::sqrt(P), eI = I * std::hypot(egd / gd, 0.5 * eP / P);
    rows.push_back({{"run", p.run->name},
                    {"kn_over_P", j.at("scene").at("dem").at("kn_over_P")},
                    {"mu_p", j.at("scene").at("dem").at("mu_p")},
                    {"I", I},
                    {"I_err", eI},
                    {"mu", mu},
                    {"mu_err", emu},
                    {"tau", tau},
                    {"P", P},
                    {"dt", j.at("time_step").at("dt")},
                    {"steps", j.at("steps").at("done")},
                    {"stepping_seconds", j.at("performance").at("stepping_seconds_this_process")},
                    {"particle_steps_per_second", j.at("performance").at("particle_steps_per_second")}});
  }
  return rows;
}

}  // namespace

PipelineResult run_pipeline(const PipelineOptions& opt) {
  if (opt.out.empty()) throw InputError("-o/--output: an output folder is required");
  std::ostream* log = opt.log;
  auto say = [&](const std::string& s) {
    if (log) *log << s << std::endl;
  };
  PipelineResult res;
  std::vector<PlannedRun> runs = plan(opt.campaign, opt.out);  // validates everything first
  res.runs_total = static_cast<int>(runs.size());
  for (const auto& p : runs) res.runs_reused += p.state == RunState::Reuse;
  say(fmt::format("pipeline: {} ({} groups, {} runs; {} already complete)",
                  opt.campaign.title.empty() ? opt.campaign.source_name : opt.campaign.title,
                  opt.campaign.groups.size(), runs.size(), res.runs_reused));

  io::ensure_directory(opt.out);
  io::write_file_atomic(opt.out / "campaign.toml", opt.campaign.text);
  for (const auto& g : opt.campaign.groups) {
    io::ensure_directory(opt.out / g.name);
    io::write_file_atomic(opt.out / g.name / "scene.toml", g.scene_text);
  }

  if (opt.plan_only) {
    const std::string lines = job_lines(runs, opt.program);
    io::write_file_atomic(opt.out / "jobs.txt", lines);
    res.runs_planned = static_cast<int>(std::count(lines.begin(), lines.end(), '\n'));
    say(
        fmt::format("pipeline: {} DEM run(s) to do written to {} ({} already complete); run them with any "
                    "scheduler, then the same command without --plan calibrates and reports",
                    res.runs_planned, (opt.out / "jobs.txt").string(), res.runs_reused));
    res.completed = true;
    return res;
  }
  const DemStageResult dem = run_dem_stage(runs, opt.jobs, opt.plot, log, opt.progress_every);
  res.runs_done = dem.done;
  if (dem.signal != 0) {
    res.completed = false;
    res.signal = dem.signal;
    return res;
  }

  ReportInput report;
  report.campaign = &opt.campaign;
  report.out = opt.out;
  report.plots = opt.plot;
  std::map<std::string, Calibration> calibrated;  // by group name, for rheology_from
  for (const auto& g : opt.campaign.groups) {
    GroupReport gr;
    gr.group = &g;
    for (const auto& p : runs)
      if (p.group == &g) gr.run_dirs.push_back(p.dir);
    if (g.calibrate) {
      say(fmt::format("pipeline: calibrating {} ({} runs{})", g.name, gr.run_dirs.size(),
                      g.mu_only                 ? ", mu(I) only"
                      : g.rheology_from.empty() ? ""
                                                : fmt::format(", mu(I) from {}", g.rheology_from)));
      try {
        const Calibration* law_source = nullptr;
        if (!g.rheology_from.empty()) {
          const auto it = calibrated.find(g.rheology_from);
          if (it == calibrated.end())
            throw InputError(fmt::format(
                "rheology_from = \"{}\": that group has no calibration (see its section)", g.rheology_from));
          law_source = &it->second;
        }
        Calibration gc = calibrate_group(g, runs, opt.out, opt.plot, law_source, report.warnings);
        gr.calibration = gc.json;
        gr.summary = calibration::CalibrationSummary::from_json(gc.json);
        gr.calibrated = true;
        if (!g.mu_only)  // a law without nu predicts no profile
          gr.predictions = predict_group(g, gc.profiles, gr.summary, opt.out, opt.plot, report.warnings);
        if (!g.joint_uniform_shear.empty() || !g.joint_incline.empty()) {
          say(fmt::format("pipeline: joint calibration of {} (docs/joint_fit.md)", g.name));
          try {
            gr.joint = joint_calibrate_group(g, gc.profiles, gc.json, opt.out / g.name / "calibration");
          } catch (const Error& e) {  // the group's own calibration stands; the report says why not
            report.warnings.push_back(
                fmt::format("{}: joint calibration not possible: {}", g.name, e.what()));
          }
        }
        calibrated.emplace(g.name, std::move(gc));
      } catch (const Error& e) {
        // Too few usable points (InputError) or no estimate of nu (NumericalError) is a result
        // of the campaign's data, not a bad campaign: the report says so, the other groups go on.
        gr.calibration_error = e.what();
        report.warnings.push_back(fmt::format("{}: calibration not possible: {}", g.name, e.what()));
      }
    } else {
      gr.study = study_rows(g, runs);
    }
    report.groups.push_back(std::move(gr));
  }
  res.summary = write_report(report);
  for (const auto& w : report.warnings) say("pipeline: warning: " + w);
  say(fmt::format("pipeline: report in {}", (opt.out / "report.md").string()));
  res.completed = true;
  return res;
}

}  // namespace nlrheo::pipeline
