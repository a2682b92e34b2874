// `nlrheo threshold SCENE --param KEY`: the value of KEY where the scene changes between static and
// flowing, by bisection on the sign of the lowest eigenvalue of the linearisation about I = 0 (the
// test the solver itself uses to call a scene static, solvers/threshold.hpp; docs/sweeps.md
// #threshold): h_stop(theta) or theta_stop(h) on the incline, Y_b in a cell whose walls impose no
// flow. `--param2 K2 --from --to --steps` (or --values) gives the threshold curve KEY(K2).
#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/io/plot.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/solvers/sweep.hpp"
#include "process_pool.hpp"
#include "sweep_common.hpp"

namespace nlrheo::cli {

namespace {
struct ThresholdArgs {
  std::string scene, param, param2, out = "out-threshold";
  double lo = std::nan(""), hi = std::nan("");  // NaN: not given (the bracket is searched)
  bool has_bracket() const { return !std::isnan(lo); }
  double tol = 1e-6;
  double from = 0, to = 0;
  int steps = 0;
  std::vector<double> values;
  std::vector<std::string> sets;
  int jobs = 1;
  bool log_spacing = false, no_plot = false, quiet = false;
};

struct Threshold {
  double value = 0, half_width = 0;
  int bisections = 0;
  bool flowing_above = false;
};

// The lowest eigenvalue at KEY = v (and K2 = w): < 0 flowing, >= 0 static.
class Problem {
 public:
  Problem(const ThresholdArgs& a, const SceneSource& s, std::optional<double> w) : a_(a), s_(s), w_(w) {}
  std::vector<std::pair<std::string, double>> at(double v) const {
    std::vector<std::pair<std::string, double>> kv;
    if (w_) kv.emplace_back(a_.param2, *w_);
    kv.emplace_back(a_.param, v);
    return kv;
  }
  double eigenvalue(double v) const {
    ParamReader r = reader_at(s_, a_.sets, at(v));
    const Scene scene = read_scene(r);
    r.finish();
    const double l = flow_threshold_eigenvalue(scene);
    if (!std::isfinite(l))
      throw InputError(fmt::format(
          "--param {}: the scene has no static/flowing threshold (a wall imposes flow, or the law is local "
          "or NGF: every value flows); the threshold needs walls that are neumann or dirichlet with I = 0",
          a_.param));
    return l;
  }
  // KEY's value in the scene itself (the start of the bracket search).
  double scene_value() const {
    ParamReader r = reader_at(s_, a_.sets,
                              w_ ? std::vector<std::pair<std::string, double>>{{a_.param2, *w_}}
                                 : std::vector<std::pair<std::string, double>>{});
    read_scene(r);
    std::string pointer = "/" + a_.param;
    for (char& c : pointer)
      if (c == '.') c = '/';
    const nlohmann::json& j = r.resolved();
    const nlohmann::json::json_pointer p(pointer);
    if (!j.contains(p) || !j[p].is_number()) {
      ParamReader typo = reader_at(s_, a_.sets, at(1.0));  // a misspelt key: the reader's own message
      read_scene(typo);
      typo.finish();
      throw InputError(
          fmt::format("--param {}: not a numeric key of this scene; give --lo and --hi", a_.param));
    }
    return j[p].get<double>();
  }

 private:
  const ThresholdArgs& a_;
  const SceneSource& s_;
  std::optional<double> w_;
};

// The bracket: --lo/--hi, or from the scene's value outwards by factors of 2 (values the scene
// refuses end the search on that side) until the eigenvalue changes sign.
std::pair<double, double> bracket(const ThresholdArgs& a, const Problem& p) {
  if (a.has_bracket()) return {a.lo, a.hi};
  const double v0 = p.scene_value();
  if (!(v0 > 0))
    throw InputError(
        fmt::format("--param {}: the scene's value {} is not > 0; give --lo and --hi", a.param, v0));
  const bool s0 = p.eigenvalue(v0) >= 0;
  bool up = true, down = true;
  for (int k = 1; k <= 30 && (up || down); ++k) {
    const double f = std::ldexp(1.0, k);
    for (int side = 0; side < 2; ++side) {
      bool& open = side == 0 ? up : down;
      if (!open) continue;
      const double v = side == 0 ? v0 * f : v0 / f;
      try {
        if ((p.eigenvalue(v) >= 0) != s0) return side == 0 ? std::pair{v / 2, v} : std::pair{v, v * 2};
      } catch (const InputError& e) {
        if (std::string(e.what()).find("no static/flowing threshold") != std::string::npos) throw;
        open = false;  // outside the key's range
      }
    }
  }
  throw InputError(
      fmt::format("--param {}: no static/flowing change found from {} = {} by factors of 2 up to "
                  "2^30 (or the key's range); give --lo and --hi",
                  a.param, a.param, v0));
}

Threshold find_threshold(const ThresholdArgs& a, const Problem& p) {
  auto [lo, hi] = bracket(a, p);
  const double l_lo = p.eigenvalue(lo), l_hi = p.eigenvalue(hi);
  if ((l_lo >= 0) == (l_hi >= 0))
    throw InputError(
        fmt::format("--lo {} and --hi {}: both {} (lowest eigenvalue {:.4g} and {:.4g}); the threshold needs "
                    "one static end "
                    "and one flowing end",
                    lo, hi, l_lo >= 0 ? "static" : "flowing", l_lo, l_hi));
  Threshold t;
  t.flowing_above = l_hi < 0;
  const bool static_lo = l_lo >= 0;
  while (hi - lo > 2 * a.tol && t.bisections < 200) {
    const double m = 0.5 * (lo + hi);
    if (m == lo || m == hi) break;  // round-off: the bracket cannot shrink further
    ((p.eigenvalue(m) >= 0) == static_lo ? lo : hi) = m;
    ++t.bisections;
  }
  t.value = 0.5 * (lo + hi), t.half_width = 0.5 * (hi - lo);
  return t;
}

int run_threshold(const ThresholdArgs& a) {
  check_jobs(a.jobs);
  if (!(a.tol > 0)) throw InputError(fmt::format("--tol = {}: must be > 0", a.tol));
  if (a.has_bracket() && !(a.lo < a.hi))
    throw InputError(fmt::format("--lo {} and --hi {}: --lo must be < --hi", a.lo, a.hi));
  const SceneSource src = scene_source(a.scene);
  const std::string geometry = scene_geometry(src, a.sets);
  if (is_flow2d_geometry(geometry) || geometry == "field2d")
    throw InputError(fmt::format("scene.geometry = \"{}\": threshold works on the 1D geometries", geometry));
  if (!a.param2.empty() && a.param2 == a.param)
    throw InputError(fmt::format("--param2 {}: must differ from --param", a.param2));
  std::vector<std::optional<double>> along{std::nullopt};
  if (!a.param2.empty()) {
    if (a.values.empty() && a.steps == 0)
      throw InputError("--param2: give --from, --to and --steps, or --values");
    const std::vector<double> w =
        a.values.empty() ? range_values(a.from, a.to, a.steps, a.log_spacing) : a.values;
    along.assign(w.begin(), w.end());
    // Every value of --param2 is read first: a refused one is exit 2 before any output.
    for (const auto& v : along) {
      ParamReader r = reader_at(src, a.sets, {{a.param2, *v}});
      read_scene(r);
      r.finish();
    }
  }
  nlohmann::json resolved;  // the scene at the first value of --param2 (KEY at the scene's own value)
  {
    ParamReader r = reader_at(src, a.sets,
                              along[0] ? std::vector<std::pair<std::string, double>>{{a.param2, *along[0]}}
                                       : std::vector<std::pair<std::string, double>>{});
    read_scene(r);
    r.finish();
    resolved = r.resolved();
  }
  io::check_output_folder(a.out);
  auto describe = [&](std::size_t k) {
    return along[k] ? fmt::format("{} = {}", a.param2, *along[k]) : std::string("the scene");
  };
  const std::vector<std::string> rows = run_tasks(
      along.size(), a.jobs,
      [&](std::size_t k) {
        const Threshold t = find_threshold(a, Problem(a, src, along[k]));
        return fmt::format("{}{},{},{},{}\n", along[k] ? csv_number(*along[k]) + "," : "",
                           csv_number(t.value), csv_number(t.half_width), t.bisections,
                           t.flowing_above ? "above" : "below");
      },
      describe);

  const std::string header =
      (a.param2.empty() ? "" : a.param2 + ",") + a.param + ",half_width,bisections,flowing\n";
  std::string csv = header;
  for (const auto& r : rows) csv += r;
  nlohmann::json j;
  j["param"] = a.param;
  if (!a.param2.empty()) j["param2"] = a.param2;
  j["tolerance"] = a.tol;
  j["method"] = "bisection on the sign of the lowest eigenvalue of the linearisation about I = 0";
  j["scene"] = resolved;
  j["version"] = kVersion;
  j["git_revision"] = kGitRevision;
  const std::filesystem::path out(a.out);
  io::ensure_directory(out);
  io::write_file_atomic(out / "threshold.csv", csv);
  io::write_file_atomic(out / "threshold.json", io::to_json_text(j));
  if (!a.param2.empty() && !a.no_plot) {
    const auto p =
        io::run_plot("threshold", {(out / "threshold.csv").string(), (out / "threshold.json").string(),
                                   (out / "threshold.png").string()});
    if (!p.ok) warn(p.message);
  }
  if (!a.quiet) {
    if (a.param2.empty()) {
      const auto f = [&] {  // the one row's fields
        std::vector<std::string> v;
        std::string s;
        for (char c : rows.front()) (c == ',' || c == '\n') ? (v.push_back(s), s.clear()) : void(s += c);
        return v;
      }();
      std::cout << fmt::format("threshold of {}: {:.10g} +- {:.2g} (flowing {}; {} bisections)\n", a.param,
                               std::stod(f[0]), std::stod(f[1]), f[3], f[2]);
    } else {
      std::cout << fmt::format("threshold of {} at {} values of {}\n", a.param, along.size(), a.param2);
    }
    std::cout << fmt::format("  wrote {}\n", out.string());
  }
  return kExitOk;
}
}  // namespace

Subcommand add_threshold_command(CLI::App& app) {
  auto a = std::make_shared<ThresholdArgs>();
  CLI::App* sub = app.add_subcommand(
      "threshold",
      "The static/flowing threshold of a scene key by bisection (threshold.csv, threshold.json)");
  sub->add_option("scene", a->scene, "Scene file (TOML); without one, the embedded default");
  sub->add_option("--param", a->param, "The key bisected, e.g. incline.h (h_stop) or incline.theta")
      ->required();
  auto* lo =
      sub->add_option("--lo", a->lo, "One end of the bracket (default: searched from the scene's value)");
  auto* hi = sub->add_option("--hi", a->hi, "The other end");
  lo->needs(hi), hi->needs(lo);
  sub->add_option("--tol", a->tol, "Bisect until the bracket's half width is at most this (units of --param)")
      ->capture_default_str();
  auto* p2 = sub->add_option("--param2", a->param2, "A second key: the threshold curve over its values");
  auto* from = sub->add_option("--from", a->from, "First value of --param2");
  auto* to = sub->add_option("--to", a->to, "Last value of --param2");
  auto* steps = sub->add_option("--steps", a->steps, "Number of values of --param2");
  auto* values =
      sub->add_option("--values", a->values, "Explicit values of --param2 (comma separated)")->delimiter(',');
  from->needs(to)->needs(steps)->needs(p2)->excludes(values);
  values->needs(p2)->excludes(steps);
  sub->add_flag("--log", a->log_spacing, "Geometric spacing of --param2's values");
  sub->add_option("--set", a->sets, "Override a scene key: section.key=value (repeatable)")
      ->allow_extra_args(false);
  sub->add_option("-j,--jobs", a->jobs, "Processes for the values of --param2")->capture_default_str();
  sub->add_option("-o,--out", a->out, "Output folder")->capture_default_str();
  sub->add_flag("--no-plot", a->no_plot, "Do not make threshold.png (the curve of --param2)");
  sub->add_flag("-q,--quiet", a->quiet, "Print nothing on success");
  return {sub, [a] { return run_threshold(*a); }};
}

}  // namespace nlrheo::cli
