#pragma once
/// mu_c side by side (issue 30 item 3; docs/nu_estimators.md#mu-c-table, the JSON in
/// docs/outputs.md#mu-c-table): mu_c of calibrations made in different geometries, each with the
/// data it rests on, and every row's law evaluated at every data set's lowest measured I, so that
/// a difference in mu_c can be read as a difference in the data (the laws disagree where both
/// were measured) or in the extrapolation to I -> 0 (they agree there and part below it).
///
/// Rows are of two kinds:
///   - a mu(I) fit (a calibration.json's mu(I) = mu_c + b I^alpha and the points it was fitted
///     to, `in_mu_fit`): its I range is that of its fitted points;
///   - a threshold fit (threshold_fit.json's gradient block, docs/nu_estimators.md#stopping-angle):
///     mu_c from the angles at which layers of thickness h stop, i.e. flows at I -> 0. It has no
///     I range and no b or alpha; since mu(I) = mu_c + b I^alpha >= mu_c for every b, alpha > 0,
///     its value at any I is the lower bound mu_c.
/// Rows name their data set: rows of the same runs (alpha free and alpha fixed) share it. A data
/// set's lowest measured I is the lowest I among the fitted points of all its rows (so an
/// alpha = 1 fit that left the lowest points out still shows where the data start), with the
/// measured mu there.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "nlrheo/calibration/calibration_summary.hpp"

namespace nlrheo::calibration {

/// One measured point of mu(I): mu = tau/P_b at the bulk's I, with their errors.
struct MuPoint {
  double I = 0, I_err = 0, mu = 0, mu_err = 0;
  std::string source;  ///< the run it was measured in
};

enum class MuCRowKind { MuFit, Threshold };

/// One row's input: what a calibration.json or threshold_fit.json says.
struct MuCSource {
  std::string label;  ///< e.g. "uniform shear H = 15, alpha free"
  std::string data;   ///< the data set (rows of the same runs share it); empty: the label
  std::string file;   ///< the file it was read from (provenance)
  MuCRowKind kind = MuCRowKind::MuFit;
  Estimate mu_c, b, alpha;
  bool alpha_fixed = false;
  /// (mu_c, b, alpha) covariance of the mu(I) fit; alpha's row and column 0 when it is fixed.
  /// NaN entries: unknown (the fit's errors were withheld).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  std::vector<MuPoint> points;  ///< mu(I) rows: the fitted points
  /// Threshold rows: the thicknesses of the brackets [d] and how many there are.
  double h_min = std::numeric_limits<double>::quiet_NaN();
  double h_max = std::numeric_limits<double>::quiet_NaN();
  int brackets = 0;
};

/// A row's law at one data set's lowest I. lower_bound: a threshold row (mu(I) >= mu_c).
struct MuAt {
  std::string data;
  double I = 0;
  Estimate mu;
  bool lower_bound = false;
};

/// One data set: where its measured mu(I) starts.
struct MuCDataSet {
  std::string name;
  std::optional<MuPoint> lowest;  ///< none: no measured point (a threshold fit)
};

struct MuCTableRow {
  MuCSource source;
  /// The I range of the row's fitted points (NaN for a threshold row).
  double I_min = std::numeric_limits<double>::quiet_NaN();
  double I_max = std::numeric_limits<double>::quiet_NaN();
  std::optional<MuPoint> lowest_measured;  ///< its data set's lowest point
  std::vector<MuAt> at;                    ///< the law at each data set's lowest I, in data_sets' order
};

struct MuCTable {
  std::vector<MuCDataSet> data_sets;  ///< in order of first appearance, those with a point
  std::vector<MuCTableRow> rows;
};

/// A mu(I) row from a calibration.json. InputError naming the file and key when mu_c, b, alpha or
/// the profiles are missing, when no profile is in the mu(I) fit, or when the top-level law is
/// not the mu(I) fit of points (the whole-profile fit moved it: "method": "nonlinear").
MuCSource mu_c_source_from_calibration(const std::string& label, const std::string& data,
                                       const nlohmann::json& calibration, const std::string& file);

/// The threshold row from a threshold_fit.json (its gradient block's mu_c and the brackets' h).
/// InputError naming the file when the gradient block or its mu_c is missing.
MuCSource mu_c_source_from_threshold(const std::string& label, const nlohmann::json& threshold_fit,
                                     const std::string& file);

/// mu(I) = mu_c + b I^alpha at I with the error propagated from the covariance
/// (g^T C g, g = (1, I^alpha, b I^alpha ln I)); a threshold row gives mu_c, lower_bound set.
MuAt mu_c_row_at(const MuCSource& row, const std::string& data, double I);

/// The table: data sets, each row's I range, its data set's lowest point and its law at every
/// data set's lowest I. InputError for an empty list or a label given twice.
MuCTable build_mu_c_table(const std::vector<MuCSource>& rows);

/// mu_c_table.json (docs/outputs.md#mu-c-table): {"rows": [...], "data_sets": [...], "note"}.
nlohmann::json mu_c_table_json(const MuCTable& table);

}  // namespace nlrheo::calibration
