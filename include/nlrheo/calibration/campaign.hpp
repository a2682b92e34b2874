#pragma once
/// Calibration of the non-local rheology from a set of shear-cell velocity profiles
/// (Bouzid et al., PRL 111, 238301, 2013; PHYSICS.md "Measurement"): steps 1-3 of issue 6.
///
/// Inputs (read_profile_inputs), one profile each, d = rho = 1 unless the metadata says otherwise:
///   - an `nlrheo dem` run folder: profiles.csv (z, u_x, u_x_err, sigma_zz, sigma_zz_err, ...)
///     and run.json (scene.cell.H, scene.cell.Delta, walls.shear_stress_{top,bottom}).
///     tau = mean of the two wall shear stresses (tau is uniform across the cell: the buffer
///     forcing is along z only), error half their quadrature sum; P_b = mean sigma_zz over the
///     bins with |z| <= H/2, error = mean of their errors (bins treated as fully correlated:
///     conservative); u errors = u_x_err (block standard errors), or, when the run has
///     profiles_blocks.csv, the common-mode free deviation errors from its blocks (u_blocks).
///     For the non-local forward
///     model: P(z) = sigma_zz per bin (P_err = sigma_zz_err) and P_w = mean |wall normal stress|
///     (walls.normal_stress_{top,bottom}.mean; else walls.P_w).
///   - a profile file with a metadata file next to it, `<file>.meta.toml` (or the metadata file
///     itself given as the input; a data file and its metadata given together count once):
///       format  = "lammps" | "csv"     (default: "lammps" unless the file ends in .csv)
///       tau, P_b, H, Delta             required; tau_err, P_b_err optional (default 0)
///       z_column        default "Coord1" (lammps) / "z" (csv)
///       velocity_column default "vx" (lammps) / "u_x" (csv)
///       velocity_error_column  csv only, optional (lammps: errors from the timestep blocks)
///       z_center        coordinate of the cell centre; default: midpoint of the z range
///       pressure_column optional: the measured P(z) (e.g. sigma_zz) per bin, for the
///                       non-local forward model (lammps: its block standard error is P_err)
///       P_w             optional, > 0, <= P_b: wall pressure of the analytic P(z) that the
///                       forward model uses without pressure_column (default P_w = P_b: uniform)
///       d, rho          grain diameter and density (default 1); I = |gd_inf| d / sqrt(P_b/rho)
///     "csv": a header row of column names, then numbers ('#' lines are comments).
///     "lammps": `fix ave/chunk ... bin/1d` output: '#' comment lines, the last of which names
///     the per-chunk columns ("# Chunk Coord1 Ncount vx ..."); then per output timestep a line
///     "timestep Nchunks total_count" followed by Nchunks rows. Columns are matched by name
///     (case-insensitive). The profile is the mean over the timestep blocks; with >= 2 blocks
///     the blocks give the velocity errors (the common-mode free deviation errors, see u_blocks;
///     each block is already a time average, so blocks are taken as independent), with one
///     block the fit is unweighted.
///   - files ending in .md, .txt, .png, .pdf, .json (not metadata) are skipped with a warning, so
///     `nlrheo calibrate folder/*` works on a folder with a README.
///
/// Per profile: mu = tau/P_b, the sinh fit of u on |z| <= H/2 (fit_sinh_profile),
/// I = |gd_inf| d / sqrt(P_b/rho) (error from gd_inf_err), Y_b = mu/mu_c once mu_c is known,
/// with >= 2 averaging blocks a block bootstrap of the fit (ell and gd_inf then carry the larger
/// of the fit's and the bootstrap's error),
/// and the linear-window measure of the bulk edge (linear_window_measure).
///
/// mu(I) = mu_c + b I^alpha on the above-yield points. Selection: start from the n_free + 1
/// points of highest mu (I > 0; more while their fit leaves mu_c with an infinite error), then
/// add the next point by mu while its mu exceeds the current fit's mu_c, refitting each time;
/// finally drop from the bottom points below the last mu_c.
/// Degenerate fits (l > H/2, or the fit failed) are excluded unless include_degenerate, except
/// a linear bulk (l > H/2, or l below the bin spacing), whose I is then the bulk slope's (flag
/// "linear_bulk");
/// |corr(gd, l)| > 0.99 is flagged "correlated" only (the errors already carry it).
/// Weighted when every selected point has an error (effective variance
/// sigma^2 = sigma_mu^2 + (dmu/dI sigma_I)^2, dmu/dI from the previous round), else unweighted.
///
/// nu from l(Y_b) on both sides (fit_nu), Y_b = mu/mu_c. Excluded by default: degenerate fits,
/// fits outside the linear regime (linear_window_measure > linear_window_max), failed fits and
/// Y_b within 1e-9 of 1. The error combines the fit's statistical error and the propagation of
/// the (mu_c, b, alpha) covariance (central differences of the nu fit in mu_c and alpha).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "nlrheo/calibration/block_errors.hpp"
#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/calibration/rheology_fit.hpp"

namespace nlrheo::calibration {

/// One measured velocity profile with its stresses (z relative to the cell centre).
struct ProfileData {
  std::string source;  ///< input path as given
  std::string format;  ///< "nlrheo_dem", "lammps", "csv"
  std::vector<double> z, u, u_err;  ///< u_err empty: no errors (unweighted fit)
  /// Measured P(z) per bin (sigma_zz of an nlrheo dem run, or the metadata's pressure_column);
  /// empty: not measured (the forward model then uses the analytic P(z) from P_b and P_w).
  /// P_err may be empty even when P is not.
  std::vector<double> P, P_err;
  double tau = 0, tau_err = 0, P_b = 0, P_b_err = 0, H = 0, Delta = 0;
  double P_w = 0;  ///< analytic wall pressure for the forward model; 0: not given (P_w = P_b)
  double d = 1, rho = 1;
  int blocks = 0;  ///< lammps: timestep blocks averaged
  /// u per averaging block, [block][bin] (nlrheo dem: profiles_blocks.csv; lammps: the timestep
  /// blocks); empty if the input has none. With >= 2 blocks u_err is replaced by the common-mode
  /// free deviation_errors (block_errors.hpp) and the sinh fit gets a block bootstrap.
  std::vector<std::vector<double>> u_blocks;
  std::string u_err_kind;  ///< what u_err is: "block_deviation", "block_mean", "column", "none"
};

/// Reads one profile from a DEM run folder, a metadata file or a data file with metadata.
/// InputError naming the file and the column or key on anything malformed.
ProfileData read_profile(const std::filesystem::path& input);

/// Resolves and reads a list of inputs (skipping documentation files, deduplicating a data
/// file given with its metadata). `skipped` receives one line per skipped input.
/// InputError if nothing is left or any input is malformed (all are read before returning).
std::vector<ProfileData> read_profile_inputs(const std::vector<std::filesystem::path>& inputs,
                                             std::vector<std::string>* skipped = nullptr);

/// Parses LAMMPS fix ave/chunk text (exposed for tests); `name` is used in messages.
/// Returns column name -> per-chunk mean over the timestep blocks, and the standard errors.
struct ChunkAverage {
  std::vector<std::string> names;
  std::vector<std::vector<double>> mean, stderr_;  ///< [column][chunk]; stderr_ empty if 1 block
  std::vector<std::vector<std::vector<double>>> per_block;  ///< [column][block][chunk]
  int blocks = 0;
};
ChunkAverage parse_lammps_chunk(const std::string& text, const std::string& name);

struct CampaignOptions {
  std::optional<double> fixed_alpha;
  bool include_degenerate = false;  ///< also use degenerate / non-linear fits (flags stay)
  double linear_window_max = 0.1;   ///< linear_window_measure above this: "nonlinear"
  /// No profile usable for l(Y_b): nu_linear = NaN and a warning instead of an InputError (for
  /// callers with another estimator of nu, e.g. the non-local fit).
  bool allow_missing_nu = false;
  /// Every usable profile enters mu(I), with no selection by mu_c: for data that flow at every
  /// stress by construction (uniform shear at imposed wall velocities, no buffers), where a point
  /// near mu_c is a measurement of the law, not a creeping bulk below yield.
  bool all_flowing = false;
  /// mu(I) given, not fitted (calibrate --rheology, pipeline rheology_from): no profile is needed
  /// above yield and nu comes from as few as one profile.
  std::optional<PowerLaw> given_law;
  /// The given law's (mu_c, b, alpha) covariance when it is known (the pipeline's rheology_from:
  /// another group's mu(I) fit), propagated like a fitted law's; zero: unknown (--rheology).
  Eigen::Matrix3d given_law_covariance = Eigen::Matrix3d::Zero();
  std::string given_law_source = "--rheology";  ///< where the given law comes from, for messages
};

struct ProfileResult {
  std::string source;
  double tau = 0, P_b = 0, H = 0, Delta = 0;
  double mu = 0, mu_err = 0, I = 0, I_err = 0, Y_b = 0;
  SinhFit fit;
  std::string u_err_kind;  ///< ProfileData::u_err_kind of the input
  BootstrapFit bootstrap;  ///< block bootstrap of the sinh fit (resamples = 0: no blocks)
  /// Errors used downstream (mu(I) and l(Y_b) fits): the larger of the fit's and the bootstrap's.
  double ell_err = 0, gamma_dot_inf_err = 0;
  double linear_window = 0;  ///< linear_window_measure with the fitted law (+inf at Y_b = 1)
  bool degenerate = false;  ///< l > H/2, l below the data spacing ("unresolved") or no converged fit
  bool nonlinear = false;   ///< linear_window > linear_window_max
  bool in_mu_fit = false, in_nu_fit = false;
  /// l > H/2 or l below the bin spacing (the bulk is linear within its errors): I is the weighted
  /// bulk slope's, not gd_inf's (which the fixed-edge sinh form then does not pin); the point may
  /// enter mu(I), never nu.
  bool linear_bulk = false;
  /// "degenerate", "unresolved", "nonlinear", "fit_failed", "at_yield", "correlated", "linear_bulk",
  /// "gamma_dot_inf_below_yield" (Y_b < 1 and |gamma_dot_inf| > 3 sigma: a creep floor the theory forbids)
  std::vector<std::string> flags;
};

/// The paper's divergence check, l ~ |Y_b - 1|^p with p = -1/2 expected on each side: weighted
/// least squares of ln l = ln A + p ln|Y_b - 1| (sigma of ln l = ell_err/ell) over the points
/// usable for nu on that side; above yield of l sqrt(alpha/Y_b), since l_> = sqrt(nu Y/(alpha (Y-1)))
/// carries sqrt(Y). points < 2: not determined (NaN); points == 2: exact, no error.
struct DivergenceFit {
  std::size_t points = 0;
  double exponent = 0, exponent_err = 0, prefactor = 0, chi2 = 0;
};

struct CampaignResult {
  std::vector<ProfileResult> profiles;
  MuFit mu_fit;
  NuFit nu_fit;
  ParamEstimate nu;               ///< nu_linear with the propagated error
  double nu_error_statistical = 0, nu_error_propagated = 0;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();  ///< (mu_c, b, alpha, nu)
  int selection_rounds = 0;
  DivergenceFit divergence_below, divergence_above;  ///< l ~ |Y_b - 1|^p, per side, lengths used for nu
  /// The same on every converged, non-degenerate length (the "nonlinear" flag ignored).
  DivergenceFit divergence_below_resolved, divergence_above_resolved;
  std::vector<std::string> warnings;
};

/// Steps 1-3. InputError if fewer than 3 (alpha fixed: 2) usable above-yield points (+1
/// unweighted) or no point for nu (unless allow_missing_nu). NumericalError if the mu or nu fit does not converge.
CampaignResult calibrate(const std::vector<ProfileData>& profiles, const CampaignOptions& options = {});

/// calibration.json content:
///   mu_c, b, nu: {value, error}; alpha: {value, error, fixed}; nu also has method = "linear"
///   nu_linear: {value, error, error_statistical, error_propagated_from_mu_fit, chi2, dof,
///               points_below, points_above}
///   covariance: {parameters: [mu_c, b, alpha, nu], matrix: 4x4}
///   mu_fit: {points, chi2, dof, selection_rounds, correlation, condition_number, message}
///   options, program, units, model, warnings
///   profiles: one row per input: source, tau, P_b, H, Delta, mu, mu_err, Y_b, I, I_err,
///     gamma_dot_inf(_err), ell(_err), covariance_gd_ell, correlation_gd_ell, u_edge, u_center,
///     rms_residual, chi2, dof_effective, points, converged, message, degenerate,
///     edge_nonlinearity, linear_window, nonlinear, in_mu_fit, in_nu_fit, flags
nlohmann::json campaign_json(const CampaignResult& r, const CampaignOptions& options);
/// The `[rheology]` TOML snippet (law, mu_c, b, alpha, nu) that `nlrheo solve` accepts.
std::string rheology_toml(const CampaignResult& r);
/// The same from the top-level mu_c, b, alpha, nu {value, error} of a calibration.json (after
/// the non-local fit may have replaced them; nu.method and the others' method are quoted).
std::string rheology_toml(const nlohmann::json& calibration);

}  // namespace nlrheo::calibration
