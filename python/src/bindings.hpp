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

/// `s` with the override `assignment` ("section.key=value") appended, `s` untouched. InputError
/// (the command line's message) if the override is malformed, names a key the scene does not
/// read, or breaks a rule; a scene that cannot be read yet either way (a required key missing)
/// defers the check to the solve.
SceneSource with_override(const SceneSource& s, const std::string& assignment);

/// TOML text of a dict of tables ({"cell": {"Y_b": 0.8}, ...}), nested dicts as sub-tables.
std::string toml_from_dict(const pybind11::dict& d);

/// Whether the scene is solved by the 2D solvers (field2d, split_bottom, channel): solve2d.cpp.
bool is_2d_scene(const SceneSource& s);
/// Solves a 2D scene: a Field2DResult or a FlowResult (solve2d.cpp).
pybind11::object solve_2d(const SceneSource& s);

void bind_scene_and_solve(pybind11::module_& m);
void bind_solve2d(pybind11::module_& m);
void bind_dem_and_calibrate(pybind11::module_& m);

}  // namespace nlrheo::python
