#pragma once
/// Typed, validating access to a TOML scene.
///
/// Every key is read through this class, which records it. After the scene has been built,
/// `finish()` rejects any key in the file that nothing read: a misspelt key is an error naming
/// the key, its file and line and the nearest key that *is* read, never a silent default.
/// `--set section.key=value` overrides go through `apply_override()` before reading.
/// `resolved()` returns every key that was read, with the value used (defaults included), as
/// the JSON that summaries echo.
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace nlrheo {

/// A rule a number must keep, and the text of the InputError when it does not ("must be > 0").
struct NumberRule {
  bool (*holds)(double);
  std::string_view text;
};
namespace rules {
inline constexpr NumberRule positive{+[](double v) { return v > 0; }, "must be > 0"};
inline constexpr NumberRule non_negative{+[](double v) { return v >= 0; }, "must be >= 0"};
}  // namespace rules

/// A closed interval [lo, hi] a number must lie in, and the reason for it, which the message
/// gives (the ranges of the scene's numbers: core/value_ranges.hpp).
struct Range {
  double lo, hi;
  std::string_view why;
};

class ParamReader {
 public:
  /// Parses a TOML file. Missing file or syntax error: InputError.
  static ParamReader from_file(const std::filesystem::path& path);
  /// Parses TOML text; `source_name` is used in messages (e.g. "<embedded default>").
  static ParamReader from_string(std::string_view text, std::string source_name);

  ParamReader(ParamReader&&) noexcept;
  ParamReader& operator=(ParamReader&&) noexcept;
  ~ParamReader();

  /// `section.key=value`: the value is parsed as a TOML value (number, bool, "string", array);
  /// a bare word that is not a TOML value is taken as a string. Creates the key if absent.
  /// `origin` is how the user gave it ("--set", "--param"): messages about the key name it.
  void apply_override(std::string_view assignment, std::string_view origin = "--set");

  bool has(std::string_view key) const;

  /// Reads a number (integers are accepted). Non-finite and subnormal values are rejected (the
  /// physical ranges of particular keys are in value_ranges.hpp).
  double get_double(std::string_view key);
  double get_double(std::string_view key, double fallback);
  long long get_int(std::string_view key);
  long long get_int(std::string_view key, long long fallback);
  bool get_bool(std::string_view key, bool fallback);
  std::string get_string(std::string_view key);
  std::string get_string(std::string_view key, std::string fallback);
  /// A string that must be one of `allowed`.
  std::string get_choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                         std::optional<std::string> fallback = std::nullopt);
  std::string get_choice(std::string_view key, const std::vector<std::string_view>& allowed,
                         std::optional<std::string> fallback = std::nullopt);

  /// A number and its rule, the key named once: `p.get("dem.mu_p", 0.4, rules::non_negative)`.
  double get(std::string_view key, double fallback, NumberRule rule);
  double get(std::string_view key, NumberRule rule);  ///< required
  /// The same with a physical range checked after the rule ("must be > 0" stays the first
  /// message): `p.get("cell.H", 45.0, rules::positive, ranges::kLength)`.
  double get(std::string_view key, double fallback, NumberRule rule, const Range& range);
  double get(std::string_view key, NumberRule rule, const Range& range);  ///< required
  double get(std::string_view key, const Range& range);                   ///< required, range only

  /// Validation helpers: throw InputError "`key` = value: rule".
  [[noreturn]] void fail(std::string_view key, std::string_view rule) const;
  /// `value` if it lies in `range`, else InputError "key = value: must be in [lo, hi] (why)":
  /// for numbers computed from what was read (an integer, a sum).
  double in_range(std::string_view key, double value, const Range& range) const;

  /// Throws InputError for the first key present in the scene that was never read.
  void finish() const;

  /// Every key read, with the value used, as nested JSON.
  const nlohmann::json& resolved() const;
  /// "file:line" of a key, or its override's origin ("--set", "--param"), or the source name.
  std::string where(std::string_view key) const;
  const std::string& source_name() const;

 private:
  ParamReader();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Levenshtein distance, used to suggest the nearest valid key.
std::size_t edit_distance(std::string_view a, std::string_view b);

}  // namespace nlrheo
