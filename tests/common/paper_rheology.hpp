#pragma once
// The paper's two materials as [rheology] TOML, for scenes built in test code (the same keys
// users write). The values come from the one definition in nlrheo/rheology/paper_materials.hpp.
#include <string>

#include <fmt/format.h>

#include "nlrheo/rheology/paper_materials.hpp"

namespace nlrheo::test {

/// fmt's "{}" writes the shortest digits that read back as the same double.
inline std::string rheology_toml(const PaperMaterial& m) {
  return fmt::format("[rheology]\nlaw='power'\nmu_c={}\nb={}\nalpha={}\nnu={}\n", m.mu_c, m.b, m.alpha, m.nu);
}
inline const std::string kFrictionalToml = rheology_toml(kPaperFrictional);
inline const std::string kFrictionlessToml = rheology_toml(kPaperFrictionless);
// As C strings, for the tables of cases that name a material by pointer. Inline variables defined
// before their users in every translation unit are initialised before them.
inline const char* const kFrictional = kFrictionalToml.c_str();
inline const char* const kFrictionless = kFrictionlessToml.c_str();

}  // namespace nlrheo::test
