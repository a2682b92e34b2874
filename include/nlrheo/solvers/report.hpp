#pragma once
/// What a 1D solve reports: the bulk analysis of the shear cell (the paper's sinh fit next to
/// the analytic length, and how far the bulk edge is from linear response), the profile table
/// and the summary JSON. One function per output, shared by `solve` and `sweep`.
#include <nlohmann/json.hpp>

#include "nlrheo/calibration/profile_fit.hpp"
#include "nlrheo/io/output.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo {

struct BulkAnalysis {
  bool has_fit = false;  ///< shear cell and flowing
  /// eq. (proloc) on |z| <= H/2, fitted to u sampled every d/4 (cubic interpolation from the
  /// grid): resolution-independent data, like DEM bins.
  calibration::SinhFit fit;
  double Y_bulk = 0;                ///< Y_b (cell) or Y (slab)
  double analytic_ell = 0;          ///< l_< or l_> at Y_bulk (+inf at Y = 1)
  double I_bulk_local = 0;          ///< I_loc(Y_bulk): 0 below yield
  double I_center = 0, I_edge = 0;  ///< I at z = 0 (cell) / mid-slab, and at the bulk edge z = H/2
  /// |mu(I_edge) - mu(I_loc(Y_b))| / |mu_a - mu_c| at the bulk edge: the linear window that
  /// defines l_< and l_> needs this << 1 (below yield: b I^alpha << mu_c (1 - Y); above:
  /// |I - I_loc| << I_loc to first order). Large values: the sinh fit's l is set by the buffers.
  double edge_nonlinearity = 0;
  bool linear_regime = false;  ///< edge_nonlinearity < 0.1
};

struct BulkOptions {
  bool fit = true;  ///< the sinh fit (the analysis's only costly part); off: has_fit stays false
  /// Shared by the rows of a sweep (the fit's scan table); null: none. Results are identical.
  calibration::SinhFitWorkspace* workspace = nullptr;
};

BulkAnalysis analyse_bulk(const Scene& scene, const Solution1D& sol, const BulkOptions& options = {});

/// Columns z, P, Y, I, gamma_dot, u (units d = rho = 1, time d sqrt(rho/P_b)).
io::CsvTable profile_table(const Solution1D& sol);

/// The summary: status, solver diagnostics, wall velocity, fit and analytic length, the
/// resolved scene, version and git revision.
nlohmann::json summary_json(const Scene& scene, const nlohmann::json& resolved_scene, const Solution1D& sol,
                            const BulkAnalysis& bulk);

}  // namespace nlrheo
