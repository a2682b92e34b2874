#pragma once
// Shared by the translation units of the `nlrheo._core` extension (python/nlrheo/__init__.py is
// the public face; docs there).
#include <string>
#include <vector>

#include <pybind11/pybind11.h>

#include "nlrheo/core/param_reader.hpp"

namespace nlrheo::python {

/// A scene as the command line sees it: a file or TOML text, the name messages use, and `--set`
/// overrides in order. Each use re-reads it, so every solve validates like `nlrheo solve`.
struct SceneSource {
  std::string path;                    ///< a scene file (read as `nlrheo solve PATH` reads it), or empty
  std::string text;                    ///< TOML text when there is no file
  std::string source;                  ///< the file path as given, or "<dict>"
  std::vector<std::string> overrides;  ///< "section.key=value"

  ParamReader reader() const;
};

/// TOML text of a dict of tables ({"cell": {"Y_b": 0.8}, ...}), nested dicts as sub-tables.
std::string toml_from_dict(const pybind11::dict& d);

void bind_scene_and_solve(pybind11::module_& m);
void bind_dem_and_calibrate(pybind11::module_& m);

}  // namespace nlrheo::python
