#pragma once
/// LAMMPS data files for 2D granular packings (atom_style sphere, dimension 2), so that a
/// packing moves between nlrheo and LAMMPS.
///
/// Axes: LAMMPS x is our x (periodic, [xlo, xhi) = [0, L_x)), LAMMPS y is our z, LAMMPS z is the
/// unit thickness [-0.5, 0.5]. Atom types: 1 free grain, 2 bottom-wall grain, 3 top-wall grain.
/// Atoms line: `id type diameter density x y z`. Our grains have 2D density rho = 1 (mass
/// pi r^2). LAMMPS (the Debian 2022 build, checked) computes mass = density pi d^3/6 even with
/// dimension 2, so the file carries density = 1.5/d, which gives LAMMPS the same mass pi d^2/4.
/// Reading accepts that form and the per-area form (density 1) of newer LAMMPS versions. Velocities: `id vx vy vz wx wy wz`;
/// our angular velocity w (counter-clockwise in the x–z plane) is LAMMPS wz, since LAMMPS
/// (x, y) = our (x, z) keeps the orientation.
#include <filesystem>
#include <string>

#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

/// The data file text of a state (free grains, then wall grains; ids from 1). The z extent
/// spans all grains plus one diameter.
std::string lammps_data_text(const State& s, const std::string& title);

/// Reads a data file written by lammps_data_text or by LAMMPS `write_data` (atom_style sphere).
/// Grains are reordered free, bottom, top (by id within each type); wall grains keep the
/// velocities of the file, the wall's own motion comes from the scene. Densities that do not
/// give rho = 1 are refused. InputError naming the file and line on bad input.
State read_lammps_data(const std::filesystem::path& path);

}  // namespace nlrheo::dem
