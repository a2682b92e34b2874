#pragma once
/// The measured shear-cell profiles a calibration reads (Bouzid et al., PRL 111, 238301, 2013;
/// steps 1-3 of issue 6 start from them: calibrate_steps.hpp).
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
///   - a folder `nlrheo solve` wrote for a shear cell: profile.csv with its profile.meta.toml
///     (docs/outputs.md#profile-meta); the folder is the profile's source.
///   - a profile file with a metadata file next to it, `<file>.meta.toml`, or `<stem>.meta.toml`
///     when that one's `file` key names the file or it has none (profile.csv, profile.meta.toml);
///     or the metadata file itself given as the input (a data file, its folder and its metadata
///     given together count once):
///       file    the data file, relative to the metadata's folder (default: the metadata's
///               name without .meta.toml)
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
///   - files ending in .md, .txt, .png, .pdf, .json, .py, .sh (not metadata) are skipped with a
///     warning, so `nlrheo calibrate folder/*` works on a folder with a README.
#include <filesystem>
#include <string>
#include <vector>

namespace nlrheo::calibration {

/// One measured velocity profile with its stresses (z relative to the cell centre).
struct ProfileData {
  std::string source;               ///< input path as given
  std::string format;               ///< "nlrheo_dem", "lammps", "csv"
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
  /// The input says its buffers carry no forcing (an nlrheo dem run whose run.json has
  /// scene.buffer.g = 0: uniform shear), so a sinh fit's rate cannot carry that forcing.
  bool no_buffer_forcing = false;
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
  std::vector<std::vector<double>> mean, stderr_;           ///< [column][chunk]; stderr_ empty if 1 block
  std::vector<std::vector<std::vector<double>>> per_block;  ///< [column][block][chunk]
  int blocks = 0;
};
ChunkAverage parse_lammps_chunk(const std::string& text, const std::string& name);

}  // namespace nlrheo::calibration
