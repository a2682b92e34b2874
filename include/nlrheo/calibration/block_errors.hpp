#pragma once
/// Errors of a time-averaged velocity profile from its averaging blocks, u[block][bin].
///
/// Why: the mean profile's per-bin standard error (u_x_err) counts a fluctuation that moves
/// every bin of a block together (a creeping plug drifting as a whole) as noise of each bin.
/// Both fits of the calibration are blind to that common mode (the sinh fit holds the offset
/// u_center at the edge mean, the non-local fit eliminates the offset in closed form), so those
/// errors overstate the noise the fits see (chi2/dof ~ 0.05 on the paper campaign's creeping
/// runs) and make the fitted lengths look undetermined. Two remedies, both from the blocks:
///   - deviation_errors: the standard error over blocks of u_b(z) - m_b, with m_b the block's
///     mean over the bulk bins (|z| <= H/2). Common-mode free per-bin errors; a fluctuation of
///     the block's shear rate (a tilt) still shows up, as it should.
///   - bootstrap_sinh_fit: the block bootstrap of issue 6 step 1. Blocks drawn with replacement,
///     the sinh fit repeated on each resampled mean profile; the spread of ell and gd carries
///     every correlation between bins that the blocks resolve. With few blocks (8-20) it is a
///     coarse estimate: the calibration uses the larger of it and the fit's own error.
#include <cstdint>
#include <span>
#include <vector>

namespace nlrheo::calibration {

/// Standard error over blocks of u_b(z_k) - m_b (see header). Blocks with a NaN in a bin skip
/// that bin; m_b averages the bulk bins the block has. Needs >= 2 blocks and >= 1 bulk bin
/// (InputError otherwise); bins with fewer than 2 finite blocks get NaN. Errors are at least
/// 1e-12 of the largest |u| (what an exactly common-mode fluctuation leaves is round-off).
std::vector<double> deviation_errors(const std::vector<std::vector<double>>& blocks,
                                     std::span<const double> z, double H);

struct BootstrapFit {
  int resamples = 0;  ///< drawn
  int converged = 0;  ///< resampled fits that converged (the statistics use these only)
  /// Half the 16-84 percentile range over the converged resamples (robust: a few resamples
  /// near the degenerate limit do not set it); equals the standard deviation for a normal spread.
  double ell_err = 0, gamma_dot_inf_err = 0;
  double ell_p16 = 0, ell_p84 = 0;  ///< 16th/84th percentiles of ell (asymmetric spread)
  double gamma_dot_inf_p16 = 0, gamma_dot_inf_p84 = 0;
  double ell_sd = 0, gamma_dot_inf_sd = 0;  ///< plain standard deviations (reported, not used)
};

/// Block bootstrap of fit_sinh_profile(z, mean of the drawn blocks, u_err, H): `resamples`
/// draws of blocks.size() blocks with replacement, a fixed generator seeded by `seed`, so the
/// result is reproducible. NaN errors if fewer than 10 resampled fits converge.
BootstrapFit bootstrap_sinh_fit(std::span<const double> z, const std::vector<std::vector<double>>& blocks,
                                std::span<const double> u_err, double H, int resamples = 200,
                                std::uint64_t seed = 20131202);

}  // namespace nlrheo::calibration
