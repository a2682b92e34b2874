#pragma once
// Scenes built in code for the solver tests (the same TOML keys users write).
#include <string>
#include <string_view>
#include <vector>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"
#include "paper_rheology.hpp"

namespace nlrheo::test {

/// The scene of `toml`, with `overrides` ("key=value") applied as `--set` applies them.
inline Scene scene_from(const std::string& toml, const std::vector<std::string>& overrides = {}) {
  ParamReader p = ParamReader::from_string(toml, "<test>");
  for (const std::string& o : overrides) p.apply_override(o);
  Scene s = read_scene(p);
  p.finish();
  return s;
}

/// A GoogleTest parameter name (letters, digits and '_' only) from a readable description of
/// the case: '.' becomes 'p' (Y = 0.999 -> 0p999), '-' becomes 'm', '+' is dropped, any other
/// run of characters becomes one '_'. ctest then lists e.g. HardCases.X/Y_0p999_nu_8_... .
inline std::string param_name(std::string_view text) {
  std::string out;
  for (char ch : text) {
    const bool alnum = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    if (alnum) out += ch;
    else if (ch == '.') out += 'p';
    else if (ch == '-') out += 'm';
    else if (ch == '+') continue;
    else if (!out.empty() && out.back() != '_') out += '_';
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out;
}

}  // namespace nlrheo::test
