#pragma once
// The groups of scene keys that the DEM geometries share (shear_cell.cpp reads them for the
// shear cell, incline.cpp for the incline): the grains and contact law ([dem] but dem.N), the
// shape of the glued-grain walls or base ([walls] construction, amorphous_thickness, spacing,
// roughness), and the run schedule and measurements ([run], [measure]). Each validates what it
// reads and reports a rule broken through the reader (InputError naming the key).
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/shear_cell.hpp"

namespace nlrheo::dem {

void read_grain_keys(ParamReader& p, ShearCellScene& s);
// dem.dt against the contact time of the lightest pair (needs kn_over_P and P_w set).
void check_dt_bound(ParamReader& p, const ShearCellScene& s);
// walls.construction, walls.amorphous_thickness, walls.spacing; from_file: init.lammps_data given.
void read_base_shape_keys(ParamReader& p, ShearCellScene& s, bool from_file);
void read_roughness_key(ParamReader& p, ShearCellScene& s);
void read_run_measure_keys(ParamReader& p, ShearCellScene& s);

}  // namespace nlrheo::dem
