#pragma once
/// VTK XML RectilinearGrid (.vtr) with raw appended Float64 arrays: compact and exact, read by
/// ParaView and by VTK's vtkXMLRectilinearGridReader. VTK's y axis is the scene's z.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace nlrheo::io {

/// One named point array, x fastest (n_x * n_z values).
using VtkArray = std::pair<std::string, const std::vector<double>*>;

/// The file's text: point arrays `points` on the grid x (n_x) by z (n_z); `comment` goes into an
/// XML comment after the declaration.
std::string rectilinear_vtr(const std::vector<double>& x, const std::vector<double>& z,
                            const std::vector<VtkArray>& points, std::string_view comment);

}  // namespace nlrheo::io
