#pragma once
/// The local shear rate of a measured velocity profile, window by window, and the local
/// relaxation length it implies (issue 14; docs/nu_estimators.md).
///
/// The bins with z_min <= z <= z_max are cut into consecutive windows of `bins_per_window`
/// bins, symmetrically: the bins left over form one window in the middle (a single leftover bin
/// joins the middle window), so a symmetric bin set gives mirror-image windows and the two edge
/// windows, which pin the bulk's edge rates, are full. Every window has >= 2 bins. In
/// each window the shear rate is the least-squares slope of u over its bins,
///   gamma_dot_w = sum_k c_k u_k,   c_k = (z_k - zbar_w) / sum_j (z_j - zbar_w)^2,
/// a fixed linear operator on u: a model compared with the data goes through the same
/// operator (slope_of), so bin averaging and the finite window bias model and data alike.
///
/// Errors: with >= 2 averaging blocks (ProfileData::u_blocks), the standard error of the
/// window slope over the blocks (sd / sqrt(blocks)), which carries the bins' correlations (a
/// plug that drifts as a whole moves every bin of a block together and changes no slope); else
/// sqrt(sum c_k^2 u_err_k^2) (independent bins); no errors at all: NaN.
///
/// I_w = |gamma_dot_w| d / sqrt(P_w / rho) with P_w the mean measured P of the window's bins
/// (ProfileData::P), else P_b.
///
/// Local length between windows w and w+1 (the inverse logarithmic slope of the shear rate):
///   l_loc = (z_{w+1} - z_w) / |ln(gamma_dot_{w+1} / gamma_dot_w)|,
/// defined where both rates have the data's orientation and are > 2 sigma; else NaN. Its error
/// is the linear propagation of the two rates' errors (independent windows).
#include <cstddef>
#include <vector>

#include "nlrheo/calibration/profile_inputs.hpp"

namespace nlrheo::calibration {

struct RateWindows {
  /// Per window: the bins it averages (indices into ProfileData::z) and their slope weights c_k.
  std::vector<std::vector<std::size_t>> bins;
  std::vector<std::vector<double>> weights;
  std::vector<double> z;                         ///< mean z of the window's bins
  std::vector<double> gamma_dot, gamma_dot_err;  ///< slope of u (signed, data units)
  std::vector<double> I, I_err;                  ///< |gamma_dot| d / sqrt(P/rho)
  double orientation = 1;                        ///< sign of the slope over all windows' bins together
  std::string error_kind;                        ///< "blocks", "bins" or "none"

  std::size_t size() const { return z.size(); }
  /// The same slope operator applied to another u at the data's bins (e.g. a model's).
  std::vector<double> slope_of(const std::vector<double>& u) const;
};

/// The smallest distance between neighbouring bins (+inf for fewer than 2).
double min_bin_spacing(const std::vector<double>& z);

/// InputError if fewer than 2 windows result (naming the profile and the range).
RateWindows rate_windows(const ProfileData& p, double z_min, double z_max, int bins_per_window);

/// The local length l_loc between neighbouring windows (size() - 1 values, at the midpoints).
struct LocalLengths {
  std::vector<double> z, ell, ell_err;
};
LocalLengths local_lengths(const RateWindows& w);

}  // namespace nlrheo::calibration
