#pragma once
/// One profile's bulk_creep residual as a function of the law and the fit's parameters
/// (docs/nu_estimators.md#bulk_creep): what fit_bulk_creep (bulk_creep_fit.hpp) minimises per
/// profile, and what the joint calibration (joint_fit.hpp) sums over profiles under one law.
/// One code for both, so the joint fit's bulk term is the estimator's own likelihood, not a
/// number derived from it.
///
/// The data are the window shear rates of the bulk |z| <= z_e = H/2 - margin d
/// (rate_windows.hpp) with their errors, or relative residuals (sigma = |rate|) without errors.
/// The fit's parameters are x = (ln a, ln I_lo, ln I_hi) below yield and (ln a, ln I_lo, ln I_hi,
/// ln I_b) above it, a being the model's non-local parameter (nu; A for NGF). With I_b in x the
/// law's mu_c is replaced by mu_b - b I_b^alpha (mu_b = tau/P_b): the bulk flows at I_b whatever
/// mu_c, so an above-yield profile depends on b and alpha (the slope at I_b) but not on mu_c.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/calibration/rate_windows.hpp"
#include "nlrheo/rheology/friction_law.hpp"

namespace nlrheo {

struct BulkCreepOptions;
class BulkLaw;

class BulkCreepModel {
 public:
  /// InputError when the profile cannot be used: fewer than 2 windows in the bulk, a measured
  /// P(z) the solver cannot take, a window rate error that is not > 0.
  BulkCreepModel(const calibration::ProfileData& p, const BulkCreepOptions& options, const BulkLaw& model);
  ~BulkCreepModel();
  BulkCreepModel(BulkCreepModel&&) noexcept;
  BulkCreepModel& operator=(BulkCreepModel&&) noexcept;

  const calibration::ProfileData& profile() const;
  const calibration::RateWindows& data() const;
  const std::vector<double>& sigma() const;  ///< the residuals' denominators, per window
  bool weighted() const;                     ///< the windows have errors (else relative residuals)
  double mu_b() const;                       ///< tau / P_b
  double z_edge() const;                     ///< z_e
  std::size_t size() const;                  ///< windows

  /// x's start from the measured rates: ln a, the edge windows' I (a floor where a window shows no
  /// flow) and, above yield, the slowest window's I.
  Eigen::VectorXd start(double a, bool above_yield) const;
  /// The law that the bulk is solved with at x: mu_c = mu_b - b I_b^alpha when x has I_b.
  PowerLaw law_at(const PowerLaw& law, const Eigen::VectorXd& x) const;
  /// (model rate - data rate) / sigma per window at x; NaN-filled when the solve fails (why, if
  /// given, says why). Warm-started from the previous solve (a small roughness of the residual,
  /// about 1e-6 of chi2: the stall rule of BulkCreepOptions::least_squares).
  void residuals(const PowerLaw& law, const Eigen::VectorXd& x, Eigen::VectorXd& r,
                 std::string* why = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlrheo
