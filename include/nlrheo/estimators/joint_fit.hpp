#pragma once
/// The joint calibration (issue 30 item 4; docs/joint_fit.md): one law fitted to three data
/// sets of one material at once, and each set predicted from the other two (leave-one-out).
///
/// The data sets and their terms of -2 ln L (each relative to its saturated value, so each is a
/// chi2-like misfit with its number of points beside it):
///   uniform_shear  mu(I) points of uniform shear, (mu_c + b I^alpha - mu_k)/sigma_k;
///   bulk_creep     the buffered cell's bulk window rates, the bulk_creep estimator's own
///                  residuals (bulk_creep_model.hpp) with its nuisance parameters per run (the
///                  edge rates; above yield the bulk rate I_b, whose law then has mu_c' = mu_b -
///                  b I_b^alpha, so above-yield runs test b, alpha and nu but not mu_c);
///   incline        the stopping-angle brackets' interval-censored likelihood
///                  (calibration/threshold_fit.hpp), as the deviance 2 (ln L_sat - ln L).
/// Models and their parameters (fitted as logarithms, reported in natural units):
///   gradient  (mu_c, b, alpha, nu): mu(I) = mu_c + b I^alpha, threshold (mu_c, nu), bulk nu;
///   ngf       (mu_s, b, A), alpha = 1: mu(I) = mu_s + b I, threshold (mu_s, A), bulk A.
/// Minimised by Levenberg-Marquardt (calibration/least_squares.hpp) on the residuals of all
/// sets, the brackets' as signed deviance residuals (sum of squares = the deviance). The
/// Jacobian is block-wise: closed form for the mu(I) points, central differences of the
/// closed-form threshold for the brackets, and central differences per run for the bulk (a run
/// depends on the law and its own nuisances only). Covariance: the inverse of the information
/// J^T J (mu(I), bulk) plus the exact Hessian of the brackets' -ln L, over every free parameter
/// (so the nuisances are marginalised), not scaled by chi2/dof (the per-set chi2 say how well
/// the law fits).
///
/// Not determined: a law parameter that the sets fitted do not pin (its information is
/// numerically zero, or its error in ln is above `undetermined_ln_error`, i.e. the data fix it
/// to less than a factor e) is held at its start value, said in `held`/`why_held`, and the fit
/// repeated; e.g. b and alpha when only the incline is fitted.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "nlrheo/calibration/least_squares.hpp"
#include "nlrheo/calibration/profile_inputs.hpp"
#include "nlrheo/calibration/threshold_fit.hpp"
#include "nlrheo/estimators/bulk_creep_fit.hpp"

namespace nlrheo {

enum class JointModel { Gradient, Ngf };
/// The data sets, in this order everywhere (JointFit::sets, names in JSON).
enum class JointSet { UniformShear = 0, BulkCreep = 1, Incline = 2 };
inline constexpr int kJointSets = 3;
const char* joint_set_name(JointSet s);  ///< "uniform_shear", "bulk_creep", "incline"

struct JointMuPoint {
  double I = 0, mu = 0, sigma = 0;  ///< sigma > 0: mu's error (with I's through the slope, if wanted)
  std::string source;
};

struct JointData {
  std::vector<JointMuPoint> mu_points;                   ///< uniform shear
  std::vector<calibration::ProfileData> creep_profiles;  ///< the buffered cell (block errors needed)
  std::vector<calibration::StoppingBracket> brackets;    ///< the incline
  double sigma_deg = 0.5;                                ///< the brackets' scatter (threshold_fit.hpp)
};

struct JointOptions {
  /// The start of every fit and the value of a parameter held there (not determined):
  /// gradient (mu_c, b, alpha, nu), ngf (mu_s, b, A). It also classifies each bulk run as below
  /// (tau/P_b < mu_c) or above yield, once, for every fit.
  std::vector<double> start;
  BulkCreepOptions bulk;               ///< windows, margin, pressure (as the bulk_creep estimator's)
  double undetermined_ln_error = 1.0;  ///< hold a parameter whose error in ln is above this
  /// Parameters held at their start in every fit (empty: none), e.g. alpha = 1, or one
  /// parameter of a profile likelihood.
  std::vector<bool> fixed;
  /// The fits' stopping rules: the bulk's (its stall rule for warm-started solves), with more
  /// iterations, since the law and some 50 nuisances move together (the committed NGF fits take
  /// 70-170).
  calibration::LeastSquaresOptions least_squares = [] {
    calibration::LeastSquaresOptions o = BulkCreepOptions{}.least_squares;
    o.max_iterations = 400;
    return o;
  }();
};

/// One bulk run of a fit: its misfit and nuisance parameters.
struct JointRun {
  std::string source;
  double Y_b = 0;  ///< tau/(mu_c P_b) at the start law
  bool above_yield = false;
  int windows = 0;
  double chi2 = 0;
  double I_lo = 0, I_hi = 0, I_b = 0;  ///< fitted edge rates, bulk rate (0 below yield)
};

/// One data set in a fit: in the fit or only evaluated with its law (a prediction).
struct JointSetResult {
  JointSet set = JointSet::UniformShear;
  bool present = false;             ///< the data has this set
  bool fitted = false;              ///< it entered the fit (else: predicted, or absent)
  int points = 0;                   ///< mu(I) points, bulk windows, brackets
  double chi2 = 0;                  ///< sum of squared residuals; brackets: the deviance
  int inside = -1;                  ///< incline: brackets the law passes through (-1 for other sets)
  std::vector<double> theta_model;  ///< incline: the law's stopping angle per bracket
  std::vector<JointRun> runs;       ///< bulk_creep: per run (nuisances refitted under the law)
  bool converged = true;            ///< bulk_creep prediction: its nuisance fit converged
};

struct JointFit {
  JointModel model = JointModel::Gradient;
  std::vector<std::string> names;     ///< the law's parameters
  Eigen::VectorXd value, error;       ///< natural units; error NaN when held
  Eigen::MatrixXd correlation;        ///< of the free parameters (held rows/columns NaN)
  std::vector<bool> held;             ///< held at its start value (not determined)
  std::vector<std::string> why_held;  ///< why, per parameter ("" when free)
  std::array<JointSetResult, kJointSets> sets;
  std::array<bool, kJointSets> fitted_sets{};
  double chi2 = 0;     ///< the sum over the fitted sets
  int points = 0;      ///< residuals of the fitted sets
  int parameters = 0;  ///< free law parameters + bulk nuisances
  int dof = 0;
  int iterations = 0;
  bool converged = false;
  std::string message;
};

/// The law's parameter names: gradient mu_c, b, alpha, nu; ngf mu_s, b, A.
std::vector<std::string> joint_parameter_names(JointModel m);

/// Validates (InputError naming the item: start of the model's size, finite and > 0; mu points
/// with I, sigma > 0 and mu finite; bulk profiles with block or bin errors; brackets as
/// fit_threshold; at least one set among `use`), then fits the sets in `use` and evaluates the
/// others present with the fitted law. Non-convergence is a result (converged = false, message).
JointFit fit_joint(const JointData& data, JointModel model, const JointOptions& options,
                   std::array<bool, kJointSets> use = {true, true, true});

/// One row of the leave-one-out table: the set held out, the law fitted to the others, the
/// held-out set's misfit under it (the prediction), and its misfit under its own best law (the
/// set fitted alone) for scale. The prediction's misfit does not allow for the uncertainty of
/// the law it was made with (a law the other sets pin loosely predicts badly without being
/// wrong), so the row's verdict is the parameter goodness of fit (Maltoni and Schwetz, Phys.
/// Rev. D 68, 033020, 2003):
///   consistency = chi2_joint - chi2_without - chi2_alone,
/// the price in chi2 of making the held-out set and the others share one law, which is a chi2
/// on consistency_dof = free(without) + free(alone) - free(joint) law parameters (those both
/// sides determine) when one law holds for all. Beside it, whether the other sets agree among
/// themselves:
///   others_consistency = chi2_without - sum over the other sets t of chi2_alone(t),
/// a chi2 on sum free(alone t) - free(without) when they do. One set made with another law
/// shows as the row whose others agree (others_consistency small) while it does not
/// (consistency large); in the other rows the others disagree among themselves, since the odd
/// set is among them.
struct LeaveOneOutRow {
  JointSet held_out = JointSet::UniformShear;
  JointFit without;       ///< the fit without the set
  JointSetResult misfit;  ///< the held-out set under that law
  JointSetResult alone;   ///< the set under its own fit alone
  JointFit alone_fit;     ///< that fit
  double consistency = 0;
  int consistency_dof = 0;
  double others_consistency = 0;
  int others_consistency_dof = 0;
};

/// The joint fit with every set present, and a leave-one-out row for each present set (needs at
/// least two present sets).
struct JointCalibration {
  JointFit joint;
  std::vector<LeaveOneOutRow> leave_one_out;
};
JointCalibration calibrate_joint(const JointData& data, JointModel model, const JointOptions& options);

/// joint_fit.json's section of one model (docs/outputs.md#joint-fit): {joint: {parameters,
/// correlation, sets, chi2, points, parameters_free, dof, converged, message}, leave_one_out:
/// [{held_out, fitted_on, law, misfit, alone, alone_law, consistency: {chi2, dof},
/// others_consistency: {chi2, dof}}]}.
nlohmann::json joint_calibration_json(const JointCalibration& c);
/// The tables of a joint_fit.json (its "gradient" and/or "ngf" sections) in Markdown: the
/// joint law, the misfit per set, the leave-one-out table. For the report and the README.
std::string joint_fit_markdown(const nlohmann::json& joint_fit);

namespace detail {
/// The joint problem's residual and block Jacobian at the start (all law parameters free, every
/// present set fitted), for the test against central differences of the residual.
struct JointJacobianCheck {
  Eigen::MatrixXd block, numerical;
};
JointJacobianCheck joint_jacobian_check(const JointData& data, JointModel model, const JointOptions& options);
}  // namespace detail

}  // namespace nlrheo
