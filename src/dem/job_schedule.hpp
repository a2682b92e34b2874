#pragma once
// The schedule of a DEM job (job.cpp): the time step and, in steps, the transient, the averaging
// window, the sampling and the checkpoints, checked against the scene.
#include <cstdint>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/dem/shear_cell.hpp"
#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem::detail {

struct JobSchedule {
  ContactParams contact;                   // the scene's, with n_c from dem.dt when that is given
  double t_c = 0;                          // contact time of the stiffest pair
  double dt = 0;                           // t_c / n_c
  std::uint64_t transient = 0, total = 0;  // steps
  std::uint64_t sample_steps = 1;          // steps between samples
  std::uint64_t n_samples = 0;             // samples in the averaging window
  std::uint64_t checkpoint_steps = 0;      // steps between checkpoints; 0 = none
};

// The schedule of scene sc for the packing `state`; a rule broken is reported through reader
// (InputError naming the key).
JobSchedule plan_schedule(const ShearCellScene& sc, const State& state, ParamReader& reader);

}  // namespace nlrheo::dem::detail
