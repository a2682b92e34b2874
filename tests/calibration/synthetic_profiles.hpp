#pragma once
// Certified synthetic shear-cell profiles from our own 1D solver (issue 6 calibration tests and
// the example data set data/calibration/synthetic/).
//
// Linear response by construction: uniform pressure (P_w = P_b = 1, so the "buffers" carry no
// forcing) and a tiny wall perturbation, I = 1e-12 below yield (the bulk creeps with the
// exponential l_<), I = 1.0001 I_loc(Y_b) above (the bulk relaxes to I_loc(Y_b) with l_>).
// Then gamma_dot_inf -> I_loc(Y_b) and ell -> l_<, l_> up to the finite-cell and grid errors
// (tests/solver/test_sweep.cpp: ell to 2e-3).
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/rheology/paper_materials.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo::test {

using PaperLaw = PaperMaterial;
inline constexpr const PaperLaw& kFrictionalLaw = kPaperFrictional;
inline constexpr const PaperLaw& kFrictionlessLaw = kPaperFrictionless;

inline constexpr double kCellH = 45, kCellDelta = 5;

inline std::string synthetic_scene(const PaperLaw& law, double Y_b, int n = 1101) {
  const std::string walls = Y_b < 1 ? "type='dirichlet'\nI=1e-12\n" : "type='local'\nfactor=1.0001\n";
  return fmt::format(
      "[rheology]\nlaw='power'\nmu_c={:.17g}\nb={:.17g}\nalpha={:.17g}\nnu={:.17g}\n"
      "[cell]\nH={}\nDelta={}\nP_b=1\nP_w=1\nY_b={:.17g}\n[grid]\nn={}\n"
      "[boundary.bottom]\n{}[boundary.top]\n{}",
      law.mu_c, law.b, law.alpha, law.nu, kCellH, kCellDelta, Y_b, n, walls, walls);
}

/// One solved profile as the calibration reads it (z from the cell centre, no errors).
inline calibration::ProfileData synthetic_profile(const PaperLaw& law, double Y_b) {
  ParamReader p = ParamReader::from_string(synthetic_scene(law, Y_b), "<synthetic>");
  Scene scene = read_scene(p);
  p.finish();
  const Solution1D sol = solve_scene(scene);
  if (sol.status != FlowStatus::Flowing)
    throw NumericalError("synthetic profile not flowing: " + sol.message);
  calibration::ProfileData d;
  d.source = fmt::format("{}_Y{:.3f}", law.name, Y_b);
  d.format = "csv";
  d.z = sol.field.z, d.u = sol.u;
  d.tau = std::fabs(sol.tau), d.P_b = 1, d.H = kCellH, d.Delta = kCellDelta;
  return d;
}

inline std::vector<double> synthetic_Y_below() { return {0.6, 0.7, 0.8, 0.9}; }
inline std::vector<double> synthetic_Y_above(const PaperLaw& law) {
  if (law.alpha < 0.75) return {1.3, 1.5, 1.8, 2.1, 2.5};
  return {1.1, 1.2, 1.3, 1.4, 1.5};
}

}  // namespace nlrheo::test
