#pragma once
// `nlrheo calibrate --joint RUN... --joint-uniform-shear FILE --joint-incline FILE --joint-start
// FILE`: one law fitted to a material's uniform-shear mu(I) points, its buffered cell's bulk
// creep (the RUNs) and its incline's stopping-angle brackets, with the leave-one-out table
// (estimators/joint_fit.hpp; docs/joint_fit.md).
#include <string>
#include <vector>

namespace nlrheo::cli {

struct JointArgs {
  std::vector<std::string> inputs;  ///< the buffered cell's profile inputs (bulk creep)
  std::string uniform_shear;        ///< a calibration.json of uniform-shear runs (its mu(I) points)
  std::string incline;              ///< a threshold_fit.json (its brackets and sigma)
  std::string start;                ///< a calibration.json: the start and held values of each law
  std::string model = "both";       ///< gradient, ngf or both
  double bulk_margin = 0, creep_window = 2.0;
  bool analytic_pressure = false;
  std::string out;
  bool quiet = false;
};

/// Reads and validates every input, fits, then writes OUT/joint_fit.json and OUT/joint_fit.md
/// (a bad input: exit 2, nothing written).
int run_calibrate_joint(const JointArgs& args);

}  // namespace nlrheo::cli
