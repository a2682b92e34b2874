#include <string_view>

#include "embedded_scenes.hpp"  // generated: kDefaultScenes[] = {name, text}
#include "nlrheo/scene/default_scenes.hpp"

namespace nlrheo {
std::string_view embedded_scene(std::string_view name) {
  for (const auto& s : io::kDefaultScenes)
    if (name == s.name) return s.text;
  return {};
}
}  // namespace nlrheo
