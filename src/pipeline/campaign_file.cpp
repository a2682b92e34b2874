// Reading and validating campaign files (format in include/nlrheo/pipeline/campaign_file.hpp).
// toml++ directly rather than ParamReader: a campaign has arrays of tables (groups, runs),
// which scenes never have. The same rules hold: every key known, every value checked, the
// message names file:line, key, value and rule.
#include "nlrheo/pipeline/campaign_file.hpp"

#include <algorithm>
#include <fstream>
#include <set>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/estimators/calibration_run.hpp"
#include "nlrheo/scene/default_scenes.hpp"

namespace nlrheo::pipeline {

namespace {

class Reader {
 public:
  Reader(std::string source, std::filesystem::path base)
      : source_(std::move(source)), base_(std::move(base)) {}

  [[noreturn]] void fail(const toml::node* n, const std::string& key, const std::string& rule) const {
    const std::string where = n ? fmt::format("{}:{}", source_, n->source().begin.line) : source_;
    throw InputError(fmt::format("{}: {}: {}", where, key, rule));
  }

  // Rejects keys of `t` not in `allowed`, suggesting the nearest one.
  void only(const toml::table& t, const std::string& prefix,
            std::initializer_list<std::string_view> allowed) const {
    for (const auto& [k, v] : t) {
      const std::string_view key = k.str();
      bool ok = false;
      std::string_view best;
      std::size_t best_d = 1000;
      for (auto a : allowed) {
        if (a == key) ok = true;
        const std::size_t d = edit_distance(a, key);
        if (d < best_d) best_d = d, best = a;
      }
      if (!ok)
        fail(&v, prefix + std::string(key),
             fmt::format("unknown key{}",
                         best_d <= 3 ? fmt::format(" (did you mean '{}{}'?)", prefix, best) : ""));
    }
  }

  std::string string(const toml::table& t, const std::string& prefix, std::string_view key,
                     bool required) const {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) fail(&t, prefix + std::string(key), "required key is missing");
      return {};
    }
    if (!n->is_string()) fail(n, prefix + std::string(key), "must be a string");
    return std::string(**n->as_string());
  }

  std::vector<std::string> overrides(const toml::table& t, const std::string& prefix) const {
    std::vector<std::string> out;
    const toml::node* n = t.get("set");
    if (!n) return out;
    const std::string key = prefix + "set";
    if (!n->is_array()) fail(n, key, "must be an array of \"section.key=value\" strings");
    for (const auto& e : *n->as_array()) {
      if (!e.is_string()) fail(&e, key, "every entry must be a string \"section.key=value\"");
      const std::string s(**e.as_string());
      const auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0 || s.substr(0, eq).find('.') == std::string::npos)
        fail(&e, key, fmt::format("'{}' must have the form section.key=value", s));
      out.push_back(s);
    }
    return out;
  }

  double number(const toml::node* n, const std::string& key) const {
    if (!n || !(n->is_floating_point() || n->is_integer())) fail(n, key, "must be a number");
    const double v = n->value<double>().value();
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    return v;
  }

  static bool safe_name(const std::string& s) {
    if (s.empty() || s == "." || s == "..") return false;
    for (char c : s)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) return false;
    return true;
  }

  const std::string& source() const { return source_; }
  const std::filesystem::path& base() const { return base_; }

 private:
  std::string source_;
  std::filesystem::path base_;
};

std::string read_file_text(const std::filesystem::path& p, const std::string& what) {
  std::ifstream f(p);
  if (!f) throw InputError(fmt::format("{}: cannot open {}", p.string(), what));
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void load_scene(const Reader& rd, const toml::node* n, const std::string& key, CampaignGroup& g) {
  static constexpr std::string_view kEmbedded = "embedded:";
  if (g.scene.rfind(kEmbedded, 0) == 0) {
    const std::string name = g.scene.substr(kEmbedded.size());
    const std::string_view text = embedded_scene(name);
    if (text.empty())
      rd.fail(n, key, fmt::format("'{}': no scene of that name is compiled into the program", g.scene));
    g.scene_text = std::string(text);
    g.scene_name = fmt::format("<embedded {}>", name);
    g.scene_dir = std::filesystem::current_path();
    return;
  }
  std::filesystem::path p(g.scene);
  if (p.is_relative()) p = rd.base() / p;
  if (!std::filesystem::is_regular_file(p))
    rd.fail(n, key, fmt::format("'{}': no such scene file ({})", g.scene, p.string()));
  g.scene_text = read_file_text(p, "scene file");
  g.scene_name = p.lexically_normal().string();
  g.scene_dir = p.parent_path();
}

// An incline scene ([scene] geometry = "incline") makes the group an incline study: not
// calibrated (its runs are the prediction's test, not its input), predict_from the shear-cell
// calibrations whose h_stop(theta) the report compares. Read before calibrate, whose default
// it changes.
void read_incline_keys(const Reader& rd, const toml::table& t, const std::string& p, CampaignGroup& g) {
  ParamReader scene = ParamReader::from_string(g.scene_text, g.scene_name);
  g.incline = scene.has("scene.geometry") && scene.get_string("scene.geometry") == "incline";
  if (const toml::node* sn = t.get("threshold_sigma")) {  // the stopping-angle fit's scatter (degrees)
    if (!g.incline)
      rd.fail(sn, p + "threshold_sigma", "applies to incline groups only ([scene] geometry = \"incline\")");
    g.threshold_sigma = rd.number(sn, p + "threshold_sigma");
    if (!(g.threshold_sigma > 0)) rd.fail(sn, p + "threshold_sigma", "must be > 0 (degrees)");
  }
  const toml::node* n = t.get("predict_from");
  if (!n) return;
  if (!g.incline)
    rd.fail(n, p + "predict_from", "applies to incline groups only ([scene] geometry = \"incline\")");
  if (!n->is_array()) rd.fail(n, p + "predict_from", "must be an array of calibration.json files");
  for (const auto& e : *n->as_array()) {
    if (!e.is_string()) rd.fail(&e, p + "predict_from", "must be an array of calibration.json files");
    std::filesystem::path f(std::string(**e.as_string()));
    if (f.is_relative()) f = rd.base() / f;
    if (!std::filesystem::is_regular_file(f))
      rd.fail(&e, p + "predict_from", fmt::format("'{}': no such file", f.string()));
    g.predict_from.push_back(f.lexically_normal());
  }
}

// mu_c_table = [{ label, calibration, data }, ...]: the calibrations whose mu_c the incline
// group's report sets beside its threshold fit (calibration/mu_c_table.hpp).
void read_mu_c_table_key(const Reader& rd, const toml::table& t, const std::string& p, CampaignGroup& g) {
  const toml::node* n = t.get("mu_c_table");
  if (!n) return;
  const std::string key = p + "mu_c_table";
  if (!g.incline) rd.fail(n, key, "applies to incline groups only ([scene] geometry = \"incline\")");
  if (!n->is_array()) rd.fail(n, key, "must be an array of { label, calibration, data } tables");
  std::set<std::string> labels;
  for (const auto& e : *n->as_array()) {
    if (!e.is_table()) rd.fail(&e, key, "must be an array of { label, calibration, data } tables");
    const toml::table& row = *e.as_table();
    rd.only(row, key + ".", {"label", "calibration", "data"});
    MuCTableEntry m;
    m.label = rd.string(row, key + ".", "label", true);
    if (m.label.empty()) rd.fail(&e, key + ".label", "must not be empty");
    if (!labels.insert(m.label).second)
      rd.fail(&e, key + ".label", fmt::format("'{}' is used twice; labels must be unique", m.label));
    m.data = rd.string(row, key + ".", "data", false);
    std::filesystem::path f(rd.string(row, key + ".", "calibration", true));
    if (f.is_relative()) f = rd.base() / f;
    if (!std::filesystem::is_regular_file(f))
      rd.fail(&e, key + ".calibration", fmt::format("'{}': no such file", f.string()));
    m.calibration = f.lexically_normal();
    g.mu_c_table.push_back(std::move(m));
  }
}

// The joint calibration's other sets (docs/joint_fit.md): files the group's own bulk creep is
// fitted with. A calibrated group with relaxation lengths only (not mu_only, not an incline).
void read_joint_keys(const Reader& rd, const toml::table& t, const std::string& p, CampaignGroup& g) {
  for (const auto& [key, field] : {std::pair{"joint_uniform_shear", &g.joint_uniform_shear},
                                   std::pair{"joint_incline", &g.joint_incline}}) {
    const toml::node* n = t.get(key);
    if (!n) continue;
    if (!g.calibrate || g.mu_only)
      rd.fail(n, p + key, "applies to calibrated groups with bulk creep only (calibrate = true)");
    const std::string v = rd.string(t, p, key, true);
    std::filesystem::path f(v);
    if (f.is_relative()) f = rd.base() / f;
    if (!std::filesystem::is_regular_file(f))
      rd.fail(n, p + key, fmt::format("'{}': no such file", f.string()));
    *field = f.lexically_normal();
  }
}

// The calibration's rules on this group's keys: CalibrationOptions::broken_rules, the same rules
// and words as `nlrheo calibrate`'s flags. The law of rheology_from is not known yet; the rules
// ask only whether there is one, so a placeholder stands for it.
void check_calibration_rules(const Reader& rd, const toml::table& t, const std::string& prefix,
                             const CampaignGroup& g) {
  CalibrationOptions o;
  o.steps.fixed_alpha = g.fixed_alpha;
  if (!g.rheology_from.empty()) o.steps.given_law = PowerLaw{};
  o.mu_only = g.mu_only;
  o.nonlinear_parameters = g.nonlinear_fit_all ? NonlinearFitParameters::All : NonlinearFitParameters::Nu;
  o.wall_exclusion = g.wall_exclusion;
  o.window_scan = g.window_scan;
  o.creep_mu_c_scan = g.creep_mu_c_scan;
  auto key = [](CalibrationKey k) -> std::string_view {
    switch (k) {
      case CalibrationKey::Alpha: return "alpha";
      case CalibrationKey::WallExclusion: return "wall_exclusion";
      case CalibrationKey::WindowScan: return "window_scan";
      case CalibrationKey::CreepMuCScan: return "creep_mu_c_scan";
      case CalibrationKey::GivenLaw: return "rheology_from";
      case CalibrationKey::MuOnly: return "calibrate";
      case CalibrationKey::NonlinearFit: return "nonlinear_fit";
      default: return {};  // not a campaign key: its default breaks no rule
    }
  };
  auto name = [&](CalibrationKey k) {
    return key(k).empty() ? member_name(k) : prefix + std::string(key(k));
  };
  const auto broken = o.broken_rules(name);
  if (!broken.empty()) {
    const CalibrationKey k = broken.front().key;
    rd.fail(key(k).empty() ? nullptr : t.get(key(k)), name(k), broken.front().text);
  }
}

}  // namespace

std::size_t Campaign::run_count() const {
  std::size_t n = 0;
  for (const auto& g : groups) n += g.runs.size();
  return n;
}

std::vector<std::string> merge_overrides(const std::vector<std::vector<std::string>>& lists) {
  std::vector<std::string> keys, values;
  for (const auto& l : lists)
    for (const auto& s : l) {
      const auto eq = s.find('=');
      const std::string k = s.substr(0, eq);
      std::size_t i = 0;
      while (i < keys.size() && keys[i] != k) ++i;
      if (i == keys.size()) keys.push_back(k), values.push_back(s);
      else values[i] = s;
    }
  return values;
}

Campaign read_campaign_text(const std::string& text, const std::string& source_name,
                            const std::filesystem::path& base_dir) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: {}", source_name, e.source().begin.line, e.source().begin.column,
                                 e.description()));
  }
  const Reader rd(source_name, base_dir);
  rd.only(root, "", {"campaign", "group"});
  Campaign c;
  c.source_name = source_name;
  c.text = text;
  std::vector<std::string> campaign_set;
  if (const toml::node* n = root.get("campaign")) {
    if (!n->is_table()) rd.fail(n, "campaign", "must be a table [campaign]");
    const toml::table& t = *n->as_table();
    rd.only(t, "campaign.", {"title", "set"});
    c.title = rd.string(t, "campaign.", "title", false);
    campaign_set = rd.overrides(t, "campaign.");
  }
  const toml::node* groups = root.get("group");
  if (!groups || !groups->is_array_of_tables() || groups->as_array()->empty())
    rd.fail(groups ? groups : &root, "group", "at least one [[group]] table is required");
  std::set<std::string> group_names;
  for (const auto& gn : *groups->as_array()) {
    const toml::table& t = *gn.as_table();
    CampaignGroup g;
    g.name = rd.string(t, "group.", "name", true);
    const std::string p = fmt::format("group.{}.", g.name);
    if (!Reader::safe_name(g.name))
      rd.fail(t.get("name"), "group.name",
              fmt::format("'{}' must be a folder name of letters, digits, '.', '_' or '-'", g.name));
    if (!group_names.insert(g.name).second)
      rd.fail(t.get("name"), "group.name", fmt::format("'{}' is used twice; names must be unique", g.name));
    rd.only(t, p,
            {"name", "scene", "calibrate", "rheology_from", "alpha", "nonlinear_fit", "wall_exclusion",
             "window_scan", "creep_mu_c_scan", "model", "paper", "note", "set", "runs", "predict_from",
             "threshold_sigma", "mu_c_table", "joint_uniform_shear", "joint_incline"});
    g.scene = rd.string(t, p, "scene", true);
    load_scene(rd, t.get("scene"), p + "scene", g);
    read_incline_keys(rd, t, p, g);
    read_mu_c_table_key(rd, t, p, g);
    if (const toml::node* n = t.get("calibrate")) {
      if (n->is_string() && **n->as_string() == "mu_only") g.mu_only = true;
      else if (n->is_boolean()) g.calibrate = **n->as_boolean();
      else rd.fail(n, p + "calibrate", "must be true, false or \"mu_only\"");
      if (g.incline && (g.calibrate || g.mu_only))
        rd.fail(n, p + "calibrate",
                "must be false for an incline group (a study: its runs test the calibration)");
    } else if (g.incline) {
      g.calibrate = false;
    }
    if (const toml::node* n = t.get("rheology_from")) {
      const std::string src = rd.string(t, p, "rheology_from", true);
      const auto earlier = std::find_if(c.groups.begin(), c.groups.end(),
                                        [&](const CampaignGroup& e) { return e.name == src; });
      if (earlier == c.groups.end())
        rd.fail(n, p + "rheology_from",
                fmt::format("'{}': must name a group defined earlier in the file", src));
      if (!earlier->calibrate)
        rd.fail(n, p + "rheology_from",
                fmt::format("'{}': that group is not calibrated (calibrate = false)", src));
      if (!g.calibrate || g.mu_only)
        rd.fail(n, p + "rheology_from", "needs calibrate = true here: the given mu(I) serves a fit of nu");
      g.rheology_from = src;
      g.nonlinear_fit_all = false;
    }
    if (const toml::node* n = t.get("alpha")) g.fixed_alpha = rd.number(n, p + "alpha");
    if (const toml::node* n = t.get("nonlinear_fit")) {
      const std::string v = n->is_string() ? std::string(**n->as_string()) : "";
      if (v != "all" && v != "nu") rd.fail(n, p + "nonlinear_fit", "must be \"all\" or \"nu\"");
      g.nonlinear_fit_all = v == "all";
    }
    if (const toml::node* n = t.get("wall_exclusion")) g.wall_exclusion = rd.number(n, p + "wall_exclusion");
    if (const toml::node* n = t.get("window_scan")) {
      if (!n->is_array())
        rd.fail(n, p + "window_scan", "must be an array of wall exclusions in d, e.g. [1, 4, 7]");
      for (const auto& e : *n->as_array()) g.window_scan.push_back(rd.number(&e, p + "window_scan"));
    }
    if (const toml::node* n = t.get("creep_mu_c_scan")) {
      if (!n->is_array())
        rd.fail(n, p + "creep_mu_c_scan", "must be an array of mu_c values, e.g. [0.25, 0.267]");
      for (const auto& e : *n->as_array()) g.creep_mu_c_scan.push_back(rd.number(&e, p + "creep_mu_c_scan"));
    }
    if (const toml::node* n = t.get("model")) {
      const std::string v = n->is_string() ? std::string(**n->as_string()) : "";
      if (v != "gradient" && v != "both") rd.fail(n, p + "model", "must be \"gradient\" or \"both\"");
      if (v == "both" && (!g.calibrate || g.mu_only || !g.rheology_from.empty()))
        rd.fail(n, p + "model",
                "\"both\" needs calibrate = true, and mu(I) fitted here (not mu_only, not rheology_from)");
      g.model = v;
    }
    check_calibration_rules(rd, t, p, g);
    if (const toml::node* n = t.get("paper")) {
      if (!n->is_table()) rd.fail(n, p + "paper", "must be a table { mu_c, b, alpha, nu, nu_error }");
      const toml::table& pt = *n->as_table();
      rd.only(pt, p + "paper.", {"mu_c", "b", "alpha", "nu", "nu_error"});
      ReferenceValues v;
      v.mu_c = rd.number(pt.get("mu_c"), p + "paper.mu_c");
      v.b = rd.number(pt.get("b"), p + "paper.b");
      v.alpha = rd.number(pt.get("alpha"), p + "paper.alpha");
      v.nu = rd.number(pt.get("nu"), p + "paper.nu");
      if (pt.get("nu_error")) v.nu_error = rd.number(pt.get("nu_error"), p + "paper.nu_error");
      g.paper = v;
    }
    g.note = rd.string(t, p, "note", false);
    read_joint_keys(rd, t, p, g);
    const auto group_set = rd.overrides(t, p);
    const toml::node* runs = t.get("runs");
    if (!runs || !runs->is_array() || runs->as_array()->empty())
      rd.fail(runs ? runs : &t, p + "runs", "must be a non-empty array of { name = \"...\", set = [...] }");
    std::set<std::string> run_names;
    for (const auto& rn : *runs->as_array()) {
      if (!rn.is_table())
        rd.fail(&rn, p + "runs", "every run must be a table { name = \"...\", set = [...] }");
      const toml::table& rt = *rn.as_table();
      CampaignRun r;
      r.name = rd.string(rt, p + "runs.", "name", true);
      const std::string rp = fmt::format("{}runs.{}.", p, r.name);
      if (!Reader::safe_name(r.name))
        rd.fail(rt.get("name"), p + "runs.name",
                fmt::format("'{}' must be a folder name of letters, digits, '.', '_' or '-'", r.name));
      if (!run_names.insert(r.name).second)
        rd.fail(rt.get("name"), p + "runs.name", fmt::format("'{}' is used twice in the group", r.name));
      rd.only(rt, rp, {"name", "set"});
      r.overrides = merge_overrides({campaign_set, group_set, rd.overrides(rt, rp)});
      g.runs.push_back(std::move(r));
    }
    c.groups.push_back(std::move(g));
  }
  return c;
}

Campaign read_campaign_file(const std::filesystem::path& path) {
  const std::string text = read_file_text(path, "campaign file");
  return read_campaign_text(text, path.string(), path.parent_path());
}

Campaign default_campaign() {
  const std::string_view text = embedded_scene("default");
  if (text.empty()) throw Error("the default campaign is not compiled into this program");
  return read_campaign_text(std::string(text), "<embedded default campaign>",
                            std::filesystem::current_path());
}

}  // namespace nlrheo::pipeline
