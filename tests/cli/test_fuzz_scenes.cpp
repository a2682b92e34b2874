// Bad input, fuzzed (issue 16): the shipped scenes with one value mutated at random, or one key
// added, run through the real binary with a time limit per case. Every case must end in exit 0
// (a valid scene, solved) or exit 2 (refused, with nothing written in the output folder): never
// a hang, a crash, a numerical failure on an absurd value nor an internal error.
//
// The cases are drawn from a fixed seed, so a failure is reproducible: the message names the
// case (scene, mutation) and the last line the program wrote. Each scene is first capped so that
// a case that exits 0 is cheap (a small grid; a few DEM steps), then mutated: a mutation of a cap
// key (grid.n, run.steps, ...) therefore overrides the cap, and is a case like any other.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using nlrheo::test_cli::scratch;
using nlrheo::test_cli::slurp;

/// A scene as lines, with the section and key of each `key = value` line.
struct SceneText {
  struct Line {
    std::string text, section, key;  // key empty: not an assignment
  };
  std::vector<Line> lines;

  static SceneText parse(const std::string& text) {
    SceneText s;
    std::istringstream in(text);
    std::string line, section;
    while (std::getline(in, line)) {
      Line l{line, section, ""};
      const auto first = line.find_first_not_of(" \t");
      if (first != std::string::npos && line[first] == '[') {
        const auto close = line.find(']', first);
        section = line.substr(first + 1, close - first - 1);
        l.section = section;
      } else if (first != std::string::npos && line[first] != '#') {
        const auto eq = line.find('=');
        if (eq != std::string::npos) {
          std::string k = line.substr(first, eq - first);
          while (!k.empty() && k.back() == ' ') k.pop_back();
          l.key = k;
        }
      }
      s.lines.push_back(l);
    }
    return s;
  }

  /// Every "section.key" assigned in the scene, in file order.
  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    for (const auto& l : lines)
      if (!l.key.empty()) out.push_back(l.section + "." + l.key);
    return out;
  }

  /// Sets `full` ("section.key", the section possibly dotted) to the TOML text `value`:
  /// replaces the line if the key is there, else adds it to its section (made if absent).
  void set(const std::string& full, const std::string& value) {
    const auto dot = full.rfind('.');
    const std::string section = full.substr(0, dot), key = full.substr(dot + 1);
    const std::string text = key + " = " + value;
    for (auto& l : lines)
      if (l.section == section && l.key == key) {
        l.text = text;
        return;
      }
    for (std::size_t k = 0; k < lines.size(); ++k)
      if (lines[k].key.empty() && lines[k].section == section &&
          lines[k].text.find('[') != std::string::npos) {
        lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(k) + 1, Line{text, section, key});
        return;
      }
    lines.push_back(Line{"[" + section + "]", section, ""});
    lines.push_back(Line{text, section, key});
  }

  void erase(const std::string& full) {
    std::erase_if(lines, [&](const Line& l) { return !l.key.empty() && l.section + "." + l.key == full; });
  }

  std::string str() const {
    std::string out;
    for (const auto& l : lines) out += l.text + "\n";
    return out;
  }
};

/// Values that no scene should choke on: out of range, non-finite, subnormal, huge, of the wrong type.
const std::vector<std::string> kValues = {"-1",     "0",      "nan",      "inf",    "-inf",   "1e308",
                                          "-1e308", "1e-320", "2.5e3",    "-2.5e3", "1e-9",   "1e15",
                                          "0.5",    "3",      "\"text\"", "true",   "[1, 2]", "9e18"};

/// Keys a scene may leave at their defaults, added by some cases (with a value from kValues).
const std::vector<std::string> kOptionalContinuumKeys = {
    "solver.tolerance", "solver.max_iterations", "boundary.bottom.factor", "boundary.top.I",  "cell.U_w",
    "slab.U_w",         "annulus.U_i",           "planar_gravity.U_w",     "solver.ksp_rtol", "rheology.nu",
    "stray.key",        "rheology.stray"};
const std::vector<std::string> kOptionalDemKeys = {"dem.polydispersity",
                                                   "dem.dt",
                                                   "cell.L_x",
                                                   "walls.tau",
                                                   "walls.spacing",
                                                   "walls.roughness",
                                                   "walls.amorphous_thickness",
                                                   "measure.mu_c",
                                                   "dem.damp_t",
                                                   "dem.seed",
                                                   "walls.stray",
                                                   "stray.key"};

struct Case {
  std::string name;     // what was mutated, for the failure message
  std::string scene;    // the mutated scene text
  std::string command;  // "solve" or "dem"
  std::string options;  // extra command-line options
};

/// The scene with its work capped: a small grid, or a DEM run of a few steps with one sample per
/// step (the two blocks the averaging needs) and no checkpoint.
SceneText capped(const fs::path& scene, bool dem) {
  SceneText s = SceneText::parse(slurp(scene));
  const auto keys = s.keys();
  auto has = [&](const std::string& k) { return std::find(keys.begin(), keys.end(), k) != keys.end(); };
  if (dem) {
    s.erase("run.t_average");
    s.set("run.steps", "20");
    s.set("run.t_transient", "0");
    s.set("run.sample_every", "1e-6");
    s.set("run.checkpoint_every", "0");
    s.set("measure.blocks", "2");
  } else if (has("grid.n_x")) {
    s.set("grid.n_x", "17");
    s.set("grid.n_z", "17");
  } else {
    s.set("grid.n", "101");
  }
  return s;
}

std::vector<Case> draw_cases(std::mt19937_64& rng, const fs::path& scene, bool dem, int count) {
  const SceneText base = capped(scene, dem);
  const auto keys = base.keys();
  const auto& optional = dem ? kOptionalDemKeys : kOptionalContinuumKeys;
  auto pick = [&](const auto& v) {
    return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(rng)];
  };
  std::vector<Case> cases;
  cases.push_back(
      {scene.filename().string() + " (capped, unmutated)", base.str(), dem ? "dem" : "solve", ""});
  for (int k = 1; k < count; ++k) {
    SceneText s = base;
    // Three in four cases change a key of the scene, the rest add one it leaves at its default.
    const bool add = std::uniform_int_distribution<int>(0, 3)(rng) == 0;
    const std::string key = add ? pick(optional) : pick(keys);
    const std::string value = pick(kValues);
    s.set(key, value);
    cases.push_back(
        {scene.filename().string() + ": " + key + " = " + value, s.str(), dem ? "dem" : "solve", ""});
  }
  return cases;
}

struct Outcome {
  int code;
  std::string last_line;
  bool wrote_output;
};

// A hard limit per case: a case that takes longer has hung (the capped scenes take well under a
// second), and the kill makes it fail with the exit code 137 instead of stalling the suite.
constexpr int kSecondsPerCase = 20;

Outcome run_case(const Case& c, const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path scene = dir / "scene.toml", out = dir / "out", err = dir / "stderr.txt";
  std::ofstream(scene) << c.scene;
  const std::string opts = c.command == "dem" ? " --no-plot -q --threads 1" : " --no-plot -q";
  const std::string cmd = "timeout -s KILL " + std::to_string(kSecondsPerCase) + " " +
                          std::string(NLRHEO_BINARY) + " " + c.command + " " + scene.string() + " -o " +
                          out.string() + opts + c.options + " >/dev/null 2>" + err.string();
  const int status = std::system(cmd.c_str());
  Outcome o{WIFEXITED(status) ? WEXITSTATUS(status) : -1, "", false};
  std::istringstream lines(slurp(err));
  for (std::string l; std::getline(lines, l);)
    if (!l.empty()) o.last_line = l;
  o.wrote_output = fs::exists(out) && !fs::is_empty(out);
  return o;
}

// Runs the cases on two workers and returns one line per case that broke the contract.
std::vector<std::string> failures(const std::vector<Case>& cases, const fs::path& root) {
  std::vector<std::string> bad(cases.size());
  auto worker = [&](std::size_t first) {
    for (std::size_t k = first; k < cases.size(); k += 2) {
      const Outcome o = run_case(cases[k], root / std::to_string(k));
      if (o.code == 0 || (o.code == 2 && !o.wrote_output)) continue;
      bad[k] = cases[k].name + ": exit " + std::to_string(o.code) +
               (o.wrote_output ? " (output written)" : "") + ": " + o.last_line;
    }
  };
  auto second = std::async(std::launch::async, worker, 1);
  worker(0);
  second.get();
  std::erase_if(bad, [](const std::string& s) { return s.empty(); });
  return bad;
}

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += "  " + s + "\n";
  return out;
}

const fs::path kScenes = fs::path(NLRHEO_SOURCE_DIR) / "data" / "scenes";

TEST(FuzzScenes, ContinuumScenesExitZeroOrTwo) {
  std::mt19937_64 rng(16);  // issue 16
  std::vector<Case> cases;
  for (const char* name : {"shear_cell_frictional", "shear_cell_frictionless", "slab", "incline", "annulus",
                           "chute", "planar_gravity", "field2d_modulated_cell", "field2d_shear_band"}) {
    const bool two_d = std::string(name).starts_with("field2d");
    const auto drawn = draw_cases(rng, kScenes / (std::string(name) + ".toml"), false, two_d ? 15 : 20);
    cases.insert(cases.end(), drawn.begin(), drawn.end());
  }
  const fs::path root = scratch("fuzz-continuum");
  const auto bad = failures(cases, root);
  EXPECT_TRUE(bad.empty()) << bad.size() << " of " << cases.size() << " cases broke the contract:\n"
                           << joined(bad);
  if (bad.empty()) fs::remove_all(root);
}

TEST(FuzzScenes, DemScenesExitZeroOrTwo) {
  std::mt19937_64 rng(1616);
  std::vector<Case> cases;
  for (const char* name : {"dem_tiny", "dem_shear_cell_frictional", "dem_shear_cell_frictional_stress",
                           "dem_shear_cell_frictionless"}) {
    const auto drawn = draw_cases(rng, kScenes / (std::string(name) + ".toml"), true, 15);
    cases.insert(cases.end(), drawn.begin(), drawn.end());
  }
  const fs::path root = scratch("fuzz-dem");
  const auto bad = failures(cases, root);
  EXPECT_TRUE(bad.empty()) << bad.size() << " of " << cases.size() << " cases broke the contract:\n"
                           << joined(bad);
  if (bad.empty()) fs::remove_all(root);
}

}  // namespace
