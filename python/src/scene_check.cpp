// Scene.set's check (python/nlrheo/__init__.py): a scene is a value, and an override is checked
// when it is made, so a misspelt key fails at the set() that wrote it, not at every later solve.
#include <cctype>
#include <filesystem>
#include <string>

#include "bindings.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/dem/incline.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/scene/flow2d.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/scene/scene2d.hpp"

namespace nlrheo::python {

namespace {

// The scene read as the command that takes it would read it: `nlrheo dem` for a DEM scene (its
// [dem] table), `nlrheo solve` otherwise; then every key must have been read.
void read_completely(const SceneSource& s) {
  ParamReader r = s.reader();
  if (r.has("dem")) {
    const std::filesystem::path dir =
        s.path.empty() ? std::filesystem::path() : std::filesystem::path(s.path).parent_path();
    if (dem::scene_is_incline(r)) (void)dem::read_incline_scene(r);
    else (void)dem::read_shear_cell_scene(r, dir);
  } else if (r.has("scene.geometry") && r.get_string("scene.geometry") == "field2d") {
    (void)read_scene2d(r);
  } else if (r.has("scene.geometry") && is_flow2d_geometry(r.get_string("scene.geometry"))) {
    (void)read_flow2d(r);
  } else {
    (void)read_scene(r);
  }
  r.finish();
}

// Whether `message` names `key` as a whole key ("cell.Y_b" names cell.Y_b, not cell.Y_bb).
bool names_key(const std::string& message, const std::string& key) {
  for (auto at = message.find(key); at != std::string::npos; at = message.find(key, at + 1)) {
    const std::size_t end = at + key.size();
    const bool starts = at == 0 || !(std::isalnum(static_cast<unsigned char>(message[at - 1])) ||
                                     message[at - 1] == '_' || message[at - 1] == '.');
    const bool ends = end == message.size() || !(std::isalnum(static_cast<unsigned char>(message[end])) ||
                                                 message[end] == '_' || message[end] == '.');
    if (starts && ends) return true;
  }
  return false;
}

}  // namespace

SceneSource with_override(const SceneSource& s, const std::string& assignment) {
  SceneSource next = s;
  next.overrides.push_back(assignment);
  (void)next.reader();  // the assignment's own form ("section.key=value")
  try {
    read_completely(next);
  } catch (const InputError& after) {
    // The failure is this override's when it names the key (unknown, or its rule broken) or when
    // the scene read before it. Otherwise the scene cannot be read yet (a dict built up key by
    // key, a required key still to come): not this key's fault, and the solve will say what is
    // missing. (Its key is then checked by the first set that leaves a readable scene.)
    const std::string key = assignment.substr(0, assignment.find('='));
    if (names_key(after.what(), key)) throw;
    try {
      read_completely(s);
    } catch (const InputError&) {
      return next;
    }
    throw;
  }
  return next;
}

}  // namespace nlrheo::python
