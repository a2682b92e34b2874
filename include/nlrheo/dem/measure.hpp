#pragma once
/// Time-averaged profiles across the cell, with standard errors from block averaging.
///
/// Bins are slabs [z_k, z_k + w) spanning the period L_x (area A = L_x w). Per sample:
///   phi_k      = sum_i a_ik / A, a_ik = exact area of disk i inside slab k (circle segments)
///   u_x,k      = sum_i a_ik v_x,i / sum_i a_ik                      (rho = 1: mass weights)
///   sigma_k    = sigma_kin + sigma_con, compressive positive:
///     sigma_kin,ab = (1/A) [ sum_i a_ik v_a v_b - (sum a v_a)(sum a v_b)/sum a ]
///     sigma_con,ab = (1/A) sum_c s_ck l_a f_b,  l = x_i - x_j, f = force on i, s_ck = fraction
///     of the branch line (centre to centre) inside slab k (Irving–Kirkwood / method of planes:
///     the force carried across planes of constant z); sigma_xz symmetrised.
/// Wall stresses per sample: normal = top F_z/L_x and -bottom F_z/L_x, shear = -top F_x/L_x and
/// bottom F_x/L_x (positive when the top wall moves +x), from the contact forces on the walls.
/// The averaging window is cut into `blocks` equal blocks of samples; the reported error of a
/// mean is the standard deviation of block means / sqrt(blocks) (correlated samples within a
/// block count once).
#include <cstdint>
#include <string>
#include <vector>

#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem {

struct MeanErr {
  double mean = 0, err = 0;
};

struct Profiles {
  std::vector<double> z;
  std::vector<MeanErr> phi, u_x, sigma_zz, sigma_xz, sigma_xx;
  MeanErr top_normal, bottom_normal, top_shear, bottom_shear, top_vx, bottom_vx, top_z;
  std::uint64_t samples = 0;
};

class ProfileAccumulator {
 public:
  ProfileAccumulator() = default;
  /// Slabs of width `bin` from z_lo up to z_hi (rounded up to whole slabs); `total_samples`
  /// fixes the block boundaries.
  ProfileAccumulator(double z_lo, double z_hi, double bin, int blocks, std::uint64_t total_samples);

  /// One sample of the system just after advance() (uses its per-pair forces).
  void sample(const System& sys);
  Profiles result() const;
  /// u_x per block and slab ([block][slab]; NaN where a slab held no grain), e.g. to fit the
  /// bulk shear rate block by block.
  std::vector<std::vector<double>> block_u_x() const;
  /// sigma_zz (shear = false) or sigma_xz (true) per block and slab ([block][slab]), the block
  /// means behind Profiles::sigma_zz and sigma_xz (the incline's stress ratio and I per block).
  std::vector<std::vector<double>> block_stress(bool shear) const;

  /// Also keep every sample's wall stresses and positions (measure.wall_series): rows of
  /// kSeries values, step, shear and normal stress on the top wall, the same on the bottom wall
  /// (the signs of Profiles::top_shear etc.: their means are those of result()), and the mean
  /// z of the top and of the bottom wall's grain centres. Kept across serialize().
  static constexpr std::size_t kSeries = 7;
  void keep_wall_series() { series_on_ = true; }
  bool keeps_wall_series() const { return series_on_; }
  const std::vector<double>& wall_series() const { return series_; }

  std::uint64_t samples() const { return samples_; }
  std::size_t bins() const { return nbins_; }

  /// Flat state for checkpoints.
  std::vector<double> serialize() const;
  static ProfileAccumulator deserialize(const std::vector<double>& data);

 private:
  // Per block, per bin sums (kQ quantities), and per block wall sums.
  static constexpr std::size_t kQ = 8;      // a, a vx, kin xx, kin zz, kin xz, con xx, con zz, con xz
  static constexpr std::size_t kW = 7;      // top n, bottom n, top s, bottom s, top vx, bottom vx, top z
  double z_lo_ = 0, bin_ = 0.5, area_ = 0;  // area_ = L_x bin, set by the first sample
  std::size_t nbins_ = 0;
  int blocks_ = 0;
  std::uint64_t total_ = 0, samples_ = 0;
  std::vector<double> sums_;          // [block][bin][q]
  std::vector<double> wall_;          // [block][w]
  std::vector<std::uint64_t> count_;  // samples per block
  bool series_on_ = false;
  std::vector<double> series_;  // [sample][kSeries], when series_on_
  // Per-sample scratch (no allocation while sampling).
  std::vector<double> s_a_, s_vx_, s_vz_, s_vxx_, s_vzz_, s_vxz_;
};

}  // namespace nlrheo::dem
