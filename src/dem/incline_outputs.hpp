#pragma once
// What a completed DEM incline job (job.cpp, nlrheo/dem/incline.hpp) adds to the shear cell's
// outputs: the inertial number I per slab in profiles.csv, and run.json's "incline" section
// (flowing or stopped, flow rate, surface height, the bulk stress ratio against tan theta).
#include <nlohmann/json.hpp>

#include "job_outputs.hpp"
#include "nlrheo/dem/incline.hpp"
#include "nlrheo/dem/measure.hpp"

namespace nlrheo::dem::detail {

// The I and I_err columns of profiles.csv and their description (run.json csv_files).
ProfileExtras incline_profile_extras(const ProfileAccumulator& acc, const Profiles& pr,
                                     const InclineScene& s);

// run.json's "incline" section; t_end is the time at the end of the run.
nlohmann::json incline_summary(const InclineScene& s, const ProfileAccumulator& acc, const Profiles& pr,
                               const InclineMonitor& mon, double t_end);

}  // namespace nlrheo::dem::detail
