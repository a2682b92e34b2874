#pragma once
// Internal: the PNG of a DEM run's profiles (u_x, phi, sigma_zz, Y), via matplotlib.
#include <filesystem>
#include <string>

namespace nlrheo::dem::detail {
/// Empty string on success, else why not (a failed plot is a warning, not a failure).
std::string plot_profiles(const std::filesystem::path& csv, const std::filesystem::path& png);
}  // namespace nlrheo::dem::detail
