#include "nlrheo/io/vtk.hpp"

#include <cstdint>

#include <fmt/format.h>

namespace nlrheo::io {

std::string rectilinear_vtr(const std::vector<double>& x, const std::vector<double>& z,
                            const std::vector<VtkArray>& points, std::string_view comment) {
  // Raw appended binary: a UInt64 byte count, then the little-endian Float64 data, per array.
  const std::vector<double> zero{0.0};
  const std::vector<VtkArray> coords = {{"x", &x}, {"z", &z}, {"y0", &zero}};
  std::string head, blob;
  std::uint64_t offset = 0;
  auto declare = [&](const VtkArray& a) {
    head +=
        fmt::format("        <DataArray type=\"Float64\" Name=\"{}\" format=\"appended\" offset=\"{}\"/>\n",
                    a.first, offset);
    const std::uint64_t bytes = a.second->size() * sizeof(double);
    blob.append(reinterpret_cast<const char*>(&bytes), sizeof bytes);
    blob.append(reinterpret_cast<const char*>(a.second->data()), bytes);
    offset += sizeof bytes + bytes;
  };
  const std::string extent = fmt::format("0 {} 0 {} 0 0", x.size() - 1, z.size() - 1);
  head += "<?xml version=\"1.0\"?>\n";
  head += fmt::format("<!-- {} -->\n", comment);
  head +=
      "<VTKFile type=\"RectilinearGrid\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n";
  head += fmt::format("  <RectilinearGrid WholeExtent=\"{}\">\n    <Piece Extent=\"{}\">\n", extent, extent);
  head += fmt::format("      <PointData Scalars=\"{}\">\n", points.empty() ? "" : points.front().first);
  for (const auto& a : points) declare(a);
  head += "      </PointData>\n      <Coordinates>\n";
  for (const auto& a : coords) declare(a);
  head += "      </Coordinates>\n    </Piece>\n  </RectilinearGrid>\n  <AppendedData encoding=\"raw\">\n   _";
  return head + blob + "\n  </AppendedData>\n</VTKFile>\n";
}

}  // namespace nlrheo::io
