#pragma once
#include <string_view>

namespace nlrheo {
/// A text compiled into the program, by file stem: the default scene of commands run without a
/// scene file (data/scenes/shear_cell_frictional.toml), the DEM shear-cell scenes and the default
/// campaign (data/campaigns/default.toml), as they were at build time. Empty if unknown.
std::string_view embedded_scene(std::string_view name);
}  // namespace nlrheo
