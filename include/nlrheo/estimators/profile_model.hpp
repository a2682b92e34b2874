#pragma once
/// Forward model of one measured shear-cell velocity profile (issue 6, step 4): the non-local
/// law solved in the measured stresses, compared with the measured u(z).
///
/// The scene: the paper's shear cell of the profile's H and Delta (walls at z = +-L, L = H/2 +
/// Delta), stress control at the measured tau (uniform), P(z) = the measured sigma_zz per bin
/// (ProfileData::P, every bin inside the cell, with (+-L, P_w) appended when P_w is known and
/// the bins stop short of the walls; linear interpolation, constant beyond the table) or,
/// without a measured P, the analytic buffer profile from P_b and P_w (ProfileData::P_w,
/// default P_w = P_b). The wall pressure matters: it sets Y at the walls and so the injected I
/// (tests: dropping the bins within 1 d of the walls and extending P(26) to the wall biased nu
/// by 34 % on the strong-buffer set, with P_w appended 4e-4). "local" walls (I = factor
/// I_loc(Y_wall)), which need Y > 1 at the walls; a uniform grid of spacing <= max_grid_spacing,
/// odd point count (a node at z = 0). Units: the solve is in d = rho = 1; z is scaled by the
/// profile's d and the velocity by 1/sqrt(rho) (u = integral of I sqrt(P/rho)/d dz).
///
/// Comparison with the data: the model velocity at the data's z by cubic Hermite interpolation
/// (u and du/dz = gamma_dot at the nodes: fourth order, exact at nodes), the data's orientation
/// (sign of its least-squares slope: the model's tau takes that sign), and the data's arbitrary
/// velocity offset c eliminated in closed form: c = sum w_k (u_k - m_k) / sum w_k with
/// w_k = 1/u_err_k^2 (1 when the profile has no errors). Compared bins: |z| <= L - wall_exclusion
/// d (wall slip and partial bins next to the rough walls); the others get a model value too
/// but no residual.
///
/// Failures are results: a static or failed solve (or Y <= 1 at a wall, or nu too small for
/// the grid) gives status != Flowing with a message and NaN model values; only malformed
/// inputs throw (InputError naming the profile).
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/rheology/friction_law.hpp"
#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo {

struct ProfileModelOptions {
  double wall_exclusion = 1.0;     ///< in d: bins with |z| > L - wall_exclusion are not compared
  double max_grid_spacing = 0.05;  ///< in d: the solver grid's spacing is at most this
  bool measured_pressure = true;   ///< use ProfileData::P when the profile has it
  double wall_factor = 1.0;        ///< local walls: I = factor I_loc(Y_wall)
};

struct ProfilePrediction {
  FlowStatus status = FlowStatus::Failed;
  std::string message;
  std::string pressure;  ///< "measured" or "analytic"
  /// The model on the solver grid, data units (z from the cell centre; u with the fitted offset
  /// and the data's orientation applied, so it overlays the data).
  std::vector<double> z, I, u, P, Y;
  std::vector<double> s;  ///< ln I on the grid (solver units): a warm start for the next solve
  /// At every data z (same order as ProfileData::z): the model velocity (offset applied) and
  /// whether the bin is compared.
  std::vector<double> u_at_data;
  std::vector<char> used;
  std::vector<double> residuals;  ///< (u_model - u_data)/sigma over the used bins, in data order
  double offset = 0;              ///< u_data ~ u_model + offset (the eliminated nuisance parameter)
  double orientation = 1;         ///< +1: u increases with z in the data; -1: decreases
  double chi2 = 0;                ///< sum of residuals^2 (sigma = u_err, or 1 without errors)
  int points = 0;                 ///< used bins
  bool weighted = false;          ///< u_err present
  double tau = 0, Y_b = 0;        ///< the applied stress and tau/(mu_c P_b)
  int grid_points = 0;
};

/// A reusable forward model of one profile: keeps the solver (and its Newton workspace) and
/// warm-starts each solve from the last flowing solution, so the evaluations of a fit cost a
/// few Newton steps each.
class ProfileModel {
 public:
  /// InputError (naming data.source) on an unusable profile: H <= 0, no compared bin, a
  /// measured P(z) that is not positive, or sizes that do not match.
  ProfileModel(calibration::ProfileData data, ProfileModelOptions options = {});
  ~ProfileModel();
  ProfileModel(ProfileModel&&) noexcept;
  ProfileModel& operator=(ProfileModel&&) noexcept;

  ProfilePrediction predict(const Rheology& rheology);
  /// Residuals only (the fit's inner loop); false when the solve is not flowing.
  bool residuals(const Rheology& rheology, std::span<double> r, std::string* message = nullptr);

  const calibration::ProfileData& data() const { return data_; }
  const ProfileModelOptions& options() const { return options_; }
  int used_points() const { return used_points_; }
  int grid_points() const { return n_; }
  /// Sum over the compared bins of ((u - weighted mean of u) / sigma)^2: the data's own spread in
  /// the units of the residuals, what a fit's Jacobian column is measured against.
  double spread_squared() const;
  Scene scene_for(const Rheology& rheology) const;  ///< the shear-cell scene solved

 private:
  Solution1D solve(const Rheology& rheology, std::string& why, Scene& scene);
  calibration::ProfileData data_;
  ProfileModelOptions options_;
  std::vector<double> table_z_, table_P_;  ///< measured P(z) in solver units (empty: analytic)
  std::vector<char> used_;
  std::vector<double> sigma_;
  int used_points_ = 0, n_ = 0;
  double orientation_ = 1;
  std::unique_ptr<Solver1D> solver_;
  std::vector<double> last_s_;
};

/// The forward models' grid on a length (d): spacing at most max_spacing, an odd point count (a
/// node at the centre), at least 5 points.
int forward_model_grid_points(double length, double max_spacing);

/// Cubic Hermite interpolation of u from nodal u and du/dz at increasing nodes z (exact at the
/// nodes, fourth order; constant beyond the ends): the model velocity at a data bin.
double hermite(const std::vector<double>& z, const std::vector<double>& u, const std::vector<double>& du,
               double x);

/// One-shot prediction of a measured profile with a given rheology (the calibration pipeline's
/// entry point): ProfileModel(data, options).predict(rheology).
ProfilePrediction predict_profile(const Rheology& rheology, const calibration::ProfileData& data,
                                  const ProfileModelOptions& options = {});

}  // namespace nlrheo
