#pragma once
// Scenes built in code for the solver tests (the same TOML keys users write).
#include <string>

#include "nlrheo/scene/param_reader.hpp"
#include "nlrheo/scene/scene.hpp"

namespace nlrheo::test {

/// Paper parameter sets as [rheology] TOML.
inline const char* kFrictional = "[rheology]\nlaw='power'\nmu_c=0.267\nb=1.148\nalpha=1.0\nnu=8.08\n";
inline const char* kFrictionless = "[rheology]\nlaw='power'\nmu_c=0.094\nb=0.518\nalpha=0.5\nnu=7.83\n";

inline Scene scene_from(const std::string& toml) {
  ParamReader p = ParamReader::from_string(toml, "<test>");
  Scene s = read_scene(p);
  p.finish();
  return s;
}

}  // namespace nlrheo::test
