#pragma once
/// Amorphous rough walls (walls.construction = "amorphous"): each wall is a slab, about
/// walls.amorphous_thickness (2.5 d) thick, cut from a sheared disordered packing of the scene's
/// own grains and glued rigid, as the paper's "rough walls ... made of the same grains, glued
/// together" most likely were. The wall surface is then as rough as the bulk.
///
/// The packing is made by the kernel itself, deterministically from dem.seed: a cell of the
/// scene's period L_x and height 2 t + 7 d between rough row walls (walls.spacing 1.2 d,
/// walls.roughness 0.9 d: flat rows layer the packing), both walls under P_w, sheared at
/// +-0.25 for 100 time units (strain ~4, well past the start's memory), then held still for 20
/// so that it comes to rest, at k_n/P = 1e4 (overlaps ~1e-4 d). Two bands of centres, each t
/// thick, 1 d either side of the mid-plane (2.5 d and more from the row walls), are the slabs:
/// the bottom wall is the band below the mid-plane with its upper (cut) face towards the cell,
/// the top wall the band above with its lower face towards the cell.
///
/// Surface height, defined as for the row wall: the row wall's surface is the mean top (centre
/// + radius) of its grains, all of which are exposed. For a slab it is the mean top of the
/// exposed grains, those that form the upper envelope h(x) = max_p z_p + sqrt(r_p^2 - (x -
/// x_p)^2) somewhere (lower envelope, centre - radius, for the top wall). The cell geometry
/// places these surfaces as it places the row walls': H + 2 Delta apart once compacted, the
/// bottom one at -(H/2 + Delta) with a fixed bottom wall.
#include <cstddef>
#include <vector>

#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

/// The grains of one wall, surface at z = 0 (bottom wall: grains below, top wall: above).
struct WallSlab {
  std::vector<double> x, z, r;
};
struct AmorphousWalls {
  WallSlab bottom, top;
};

/// Makes the two slabs for the scene at period L_x (the packing is sheared in that same period,
/// so the slabs tile it). Throws InputError naming walls.amorphous_thickness if a slab would
/// let a free grain (diameter 1 - w) through.
AmorphousWalls make_amorphous_walls(const ShearCellScene& sc, double Lx);

/// The surface of a wall made of grains (x, z, r), periodic in x with period Lx, facing +z
/// (`up`, a bottom wall) or -z: `height` as defined above, `roughness` the standard deviation of
/// the envelope h(x) sampled every ~0.01 d, `exposed` the number of grains forming it.
struct WallSurface {
  double height = 0, roughness = 0;
  std::size_t exposed = 0;
};
WallSurface wall_surface(const std::vector<double>& x, const std::vector<double>& z,
                         const std::vector<double>& r, double Lx, bool up);
/// The same for a wall of a state (GrainType::kBottomWall faces up, kTopWall down).
WallSurface wall_surface(const State& s, GrainType wall);

/// Whether a disk of radius `probe` can pass through the slab in z without overlapping any of
/// its grains (free space on a grid of 0.02 d, with the probe shrunk by two grid steps so that
/// no passage the exact disk fits through is missed).
bool slab_leaks(const WallSlab& slab, double Lx, double probe);

/// Appends the slabs to a state of free grains: the bottom wall's surface at `bottom_surface`,
/// the top wall's lowest point 0.05 d above `top_clear`. Returns the two surface heights.
struct SurfacePair {
  double bottom, top;
};
SurfacePair add_amorphous_walls(State& s, const AmorphousWalls& w, double bottom_surface, double top_clear);

/// True if a disk at (x, z) of radius r overlaps a grain of the slab placed with its surface at
/// `surface` (for the insertion of free grains above the bottom wall).
bool overlaps_slab(const WallSlab& slab, double surface, double Lx, double x, double z, double r);

}  // namespace nlrheo::dem
