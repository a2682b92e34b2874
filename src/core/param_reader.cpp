#include "nlrheo/core/param_reader.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo {

struct ParamReader::Impl {
  toml::table root;
  std::string source;
  std::set<std::string, std::less<>> read;                     // keys consumed by the model builders
  std::map<std::string, std::string, std::less<>> overridden;  // key -> origin ("--set", "--param")
  nlohmann::json resolved = nlohmann::json::object();

  const toml::node* find(std::string_view key) const { return root.at_path(key).node(); }

  /// Every leaf key of the scene ("cell.Y_b"), in file order.
  std::vector<std::string> leaves() const {
    std::vector<std::string> out;
    auto walk = [&](auto&& self, const toml::table& t, const std::string& prefix) -> void {
      for (auto&& [k, node] : t) {
        const std::string full = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
        if (const auto* sub = node.as_table()) self(self, *sub, full);
        else out.push_back(full);
      }
    };
    walk(walk, root, "");
    return out;
  }

  /// A key of the scene that nothing has read and that is spelt almost like `key` (at most 2
  /// edits, and at most a third of the longer name, so `d` is no typo of `H`): the likely typo
  /// behind a missing required key (`Yb = 0.9` for cell.Y_b, `[rheolgy]`, `tauu`).
  std::optional<std::string> typo_of(std::string_view key) const {
    std::optional<std::string> best;
    std::size_t best_d = 3;
    for (const auto& leaf : leaves()) {
      if (read.contains(leaf) || leaf == key) continue;
      const std::size_t d = edit_distance(leaf, key);
      if (d < best_d && 3 * d <= std::max(leaf.size(), key.size())) best_d = d, best = leaf;
    }
    return best;
  }

  void record(std::string_view key, nlohmann::json value) {
    read.emplace(key);
    nlohmann::json* node = &resolved;
    std::string_view rest = key;
    while (true) {
      auto dot = rest.find('.');
      std::string part(rest.substr(0, dot));
      if (dot == std::string_view::npos) {
        (*node)[part] = std::move(value);
        return;
      }
      node = &(*node)[part];
      rest.remove_prefix(dot + 1);
    }
  }
};

ParamReader::ParamReader() : impl_(std::make_unique<Impl>()) {}
ParamReader::ParamReader(ParamReader&&) noexcept = default;
ParamReader& ParamReader::operator=(ParamReader&&) noexcept = default;
ParamReader::~ParamReader() = default;

ParamReader ParamReader::from_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(fmt::format("scene file '{}': not found or not a regular file", path.string()));
  ParamReader r;
  r.impl_->source = path.string();
  try {
    r.impl_->root = toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", path.string(), e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
  return r;
}

ParamReader ParamReader::from_string(std::string_view text, std::string source_name) {
  ParamReader r;
  r.impl_->source = std::move(source_name);
  try {
    r.impl_->root = toml::parse(text, r.impl_->source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", r.impl_->source, e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
  return r;
}

void ParamReader::apply_override(std::string_view assignment, std::string_view origin) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0)
    throw InputError(fmt::format("{} '{}': must have the form section.key=value", origin, assignment));
  std::string key(assignment.substr(0, eq));
  std::string value(assignment.substr(eq + 1));
  while (!key.empty() && key.back() == ' ') key.pop_back();
  while (!value.empty() && value.front() == ' ') value.erase(value.begin());

  // Parse the value as TOML; a bare word that is not a TOML value is a string.
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    parsed = toml::table{{"v", value}};
  }
  toml::table* table = &impl_->root;
  std::string_view rest = key;
  while (true) {
    const auto dot = rest.find('.');
    const std::string part(rest.substr(0, dot));
    if (part.empty()) throw InputError(fmt::format("{} '{}': empty key component", origin, assignment));
    if (dot == std::string_view::npos) {
      table->insert_or_assign(part, *parsed.get("v"));
      break;
    }
    auto* child = table->get(part);
    if (child == nullptr) {
      table->insert_or_assign(part, toml::table{});
      child = table->get(part);
    }
    if (!child->is_table())
      throw InputError(fmt::format("{} '{}': '{}' is a value, not a section", origin, assignment, part));
    table = child->as_table();
    rest.remove_prefix(dot + 1);
  }
  impl_->overridden.insert_or_assign(std::move(key), std::string(origin));
}

bool ParamReader::has(std::string_view key) const { return impl_->find(key) != nullptr; }

void ParamReader::fail(std::string_view key, std::string_view rule) const {
  const toml::node* n = impl_->find(key);
  std::string value = "(missing)";
  if (n == nullptr) {
    // A default that fails a rule: show the default.
    const nlohmann::json* j = &impl_->resolved;
    std::string_view rest = key;
    while (j != nullptr) {
      const auto dot = rest.find('.');
      const std::string part(rest.substr(0, dot));
      j = (j->is_object() && j->contains(part)) ? &(*j)[part] : nullptr;
      if (dot == std::string_view::npos) break;
      rest.remove_prefix(dot + 1);
    }
    if (j != nullptr) value = j->dump() + " (default)";
    // A required key that is missing is most often misspelt: name the spelling the scene has.
    else if (const auto typo = impl_->typo_of(key))
      throw InputError(fmt::format("{} = (missing): {} ({}); '{}' ({}) looks like a typo of it", key, rule,
                                   where(key), *typo, where(*typo)));
  } else {
    if (auto s = n->value<std::string>()) {
      value = fmt::format("\"{}\"", *s);
    } else if (const auto* d = n->as_floating_point()) {
      // The shortest digits that read back as the value (0.9, not toml++'s 0.90000000000000002),
      // with TOML's ".0" on a whole number (2500.0) so a float still reads as one.
      value = fmt::format("{}", d->get());
      if (value.find_first_of(".einf") == std::string::npos) value += ".0";
    } else {
      std::ostringstream os;
      n->visit([&os](const auto& v) { os << v; });
      value = os.str();
    }
  }
  throw InputError(fmt::format("{} = {}: {} ({})", key, value, rule, where(key)));
}

namespace {
const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::table: return "a section";
    case toml::node_type::array: return "an array";
    default: return "a date/time";
  }
}
}  // namespace

double ParamReader::get_double(std::string_view key) {
  const toml::node* n = impl_->find(key);
  if (n == nullptr) fail(key, "required key is missing");
  std::optional<double> v;
  if (n->is_integer()) v = static_cast<double>(*n->value<long long>());
  else if (n->is_floating_point()) v = *n->value<double>();
  if (!v) fail(key, fmt::format("must be a number, got {}", type_name(*n)));
  if (!std::isfinite(*v)) fail(key, "must be finite");
  // Subnormal numbers (|x| < 2.2e-308, not 0) are no physical value in units of d, rho and P,
  // and their reciprocal overflows: refused here once, for every key.
  if (std::fpclassify(*v) == FP_SUBNORMAL)
    fail(key, "must be 0 or of magnitude >= 2.2e-308 (a subnormal number)");
  impl_->record(key, *v);
  return *v;
}

double ParamReader::get_double(std::string_view key, double fallback) {
  if (!has(key)) {
    impl_->record(key, fallback);
    return fallback;
  }
  return get_double(key);
}

long long ParamReader::get_int(std::string_view key) {
  const toml::node* n = impl_->find(key);
  if (n == nullptr) fail(key, "required key is missing");
  std::optional<long long> v;
  if (n->is_integer()) v = *n->value<long long>();
  else if (n->is_floating_point()) {
    // 1e5 is a fine way to write an integer; 2.5 is not.
    const double d = *n->value<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9e15) v = static_cast<long long>(d);
  }
  if (!v) fail(key, "must be an integer");
  impl_->record(key, *v);
  return *v;
}

long long ParamReader::get_int(std::string_view key, long long fallback) {
  if (!has(key)) {
    impl_->record(key, fallback);
    return fallback;
  }
  return get_int(key);
}

bool ParamReader::get_bool(std::string_view key, bool fallback) {
  const toml::node* n = impl_->find(key);
  if (n == nullptr) {
    impl_->record(key, fallback);
    return fallback;
  }
  if (!n->is_boolean()) fail(key, fmt::format("must be true or false, got {}", type_name(*n)));
  const bool v = *n->value<bool>();
  impl_->record(key, v);
  return v;
}

std::string ParamReader::get_string(std::string_view key) {
  const toml::node* n = impl_->find(key);
  if (n == nullptr) fail(key, "required key is missing");
  if (!n->is_string()) fail(key, fmt::format("must be a string, got {}", type_name(*n)));
  std::string v = *n->value<std::string>();
  impl_->record(key, v);
  return v;
}

std::string ParamReader::get_string(std::string_view key, std::string fallback) {
  if (!has(key)) {
    impl_->record(key, fallback);
    return fallback;
  }
  return get_string(key);
}

std::string ParamReader::get_choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                                    std::optional<std::string> fallback) {
  return get_choice(key, std::vector<std::string_view>(allowed), std::move(fallback));
}

std::string ParamReader::get_choice(std::string_view key, const std::vector<std::string_view>& allowed,
                                    std::optional<std::string> fallback) {
  std::string v = (fallback && !has(key)) ? get_string(key, *fallback) : get_string(key);
  for (auto a : allowed)
    if (a == v) return v;
  fail(key, fmt::format("must be one of \"{}\"", fmt::join(allowed, "\", \"")));
}

double ParamReader::get(std::string_view key, double fallback, NumberRule rule) {
  const double v = get_double(key, fallback);
  if (!rule.holds(v)) fail(key, rule.text);
  return v;
}

double ParamReader::get(std::string_view key, NumberRule rule) {
  const double v = get_double(key);
  if (!rule.holds(v)) fail(key, rule.text);
  return v;
}

double ParamReader::get(std::string_view key, double fallback, NumberRule rule, const Range& range) {
  return in_range(key, get(key, fallback, rule), range);
}

double ParamReader::get(std::string_view key, NumberRule rule, const Range& range) {
  return in_range(key, get(key, rule), range);
}

double ParamReader::get(std::string_view key, const Range& range) {
  return in_range(key, get_double(key), range);
}

double ParamReader::in_range(std::string_view key, double value, const Range& range) const {
  if (!(value >= range.lo && value <= range.hi))
    fail(key, fmt::format("must be in [{:g}, {:g}] ({})", range.lo, range.hi, range.why));
  return value;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1] ? 1u : 0u)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

void ParamReader::finish() const {
  // Walk every leaf of the scene in file order; the first one nothing read is the error.
  std::optional<std::string> unused;
  auto walk = [&](auto&& self, const toml::table& t, const std::string& prefix) -> void {
    for (auto&& [k, node] : t) {
      if (unused) return;
      const std::string full = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (const auto* sub = node.as_table()) {
        self(self, *sub, full);
      } else if (!impl_->read.contains(full)) {
        unused = full;
      }
    }
  };
  walk(walk, impl_->root, "");
  if (!unused) return;

  // The nearest key read in the same section; a section the scene reads nothing of is another
  // geometry's or a misspelt one, and the nearest key elsewhere (cell.Y_b -> grid.n on an
  // incline) would mislead: then the nearest section, or the scene's geometry and its keys.
  const std::string section =
      unused->substr(0, unused->rfind('.') == std::string::npos ? 0 : unused->rfind('.'));
  auto section_of = [](const std::string& k) {
    return k.substr(0, k.rfind('.') == std::string::npos ? 0 : k.rfind('.'));
  };
  std::string best, best_section;
  std::size_t best_d = std::string::npos, best_section_d = std::string::npos;
  std::vector<std::string> geometry_keys;
  const std::string geometry = impl_->resolved.contains("scene") &&
                                       impl_->resolved["scene"].contains("geometry") &&
                                       impl_->resolved["scene"]["geometry"].is_string()
                                   ? impl_->resolved["scene"]["geometry"].get<std::string>()
                                   : std::string();
  for (const auto& k : impl_->read) {
    const std::string ks = section_of(k);
    if (ks == section) {
      const auto d = edit_distance(*unused, k);
      if (d < best_d) best_d = d, best = k;
    }
    const auto sd = edit_distance(section, ks);
    if (!ks.empty() && sd < best_section_d) best_section_d = sd, best_section = ks;
    if (!geometry.empty() && ks == geometry) geometry_keys.push_back(k);
  }
  std::string hint;
  if (!best.empty()) hint = fmt::format("; did you mean '{}'?", best);
  else if (!section.empty() && best_section_d <= 2 && best_section != section) {
    // A misspelt section ([gird]): the nearest key of the nearest section (grid.n).
    const std::string in_section = best_section + unused->substr(section.size());
    for (const auto& k : impl_->read) {
      const auto d = section_of(k) == best_section ? edit_distance(in_section, k) : std::string::npos;
      if (d < best_d) best_d = d, best = k;
    }
    hint = fmt::format("; this scene reads no [{}]: did you mean '{}'?", section, best);
  } else if (!section.empty() && !geometry_keys.empty())
    hint = fmt::format("; this scene (geometry \"{}\") reads no [{}]; its own keys: {}", geometry, section,
                       fmt::join(geometry_keys, ", "));
  else if (!section.empty()) hint = fmt::format("; this scene reads no [{}]", section);
  else {
    for (const auto& k : impl_->read) {
      const auto d = edit_distance(*unused, k);
      if (d < best_d) best_d = d, best = k;
    }
    if (!best.empty()) hint = fmt::format("; did you mean '{}'?", best);
  }
  // A file's key is located compiler-style ("scene.toml:12: ..."); an override's message starts
  // with what is wrong, its origin in brackets (an override is not a place: "--set: unknown key"
  // read as if --set itself were unknown, issue 28).
  if (const auto o = impl_->overridden.find(*unused); o != impl_->overridden.end())
    throw InputError(
        fmt::format("unknown key '{}' (given by {}; not used by this scene){}", *unused, o->second, hint));
  throw InputError(
      fmt::format("{}: unknown key '{}' (not used by this scene){}", where(*unused), *unused, hint));
}

const nlohmann::json& ParamReader::resolved() const { return impl_->resolved; }

std::string ParamReader::where(std::string_view key) const {
  if (const auto o = impl_->overridden.find(key); o != impl_->overridden.end()) return o->second;
  const toml::node* n = impl_->find(key);
  if (n == nullptr) return impl_->source;
  return fmt::format("{}:{}", impl_->source, n->source().begin.line);
}

const std::string& ParamReader::source_name() const { return impl_->source; }

}  // namespace nlrheo
