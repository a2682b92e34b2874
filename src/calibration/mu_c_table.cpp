#include "nlrheo/calibration/mu_c_table.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration {

namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double number_or_nan(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j.at(key).is_number() ? j.at(key).get<double>() : kNaN;
}

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json estimate_json(const Estimate& e) {
  return {{"value", number_or_null(e.value)}, {"error", number_or_null(e.error)}};
}

json point_json(const std::optional<MuPoint>& p) {
  if (!p) return nullptr;
  return {{"I", p->I}, {"I_err", p->I_err}, {"mu", p->mu}, {"mu_err", p->mu_err}, {"source", p->source}};
}

// The (mu_c, b, alpha) block of calibration.json's covariance; a null entry (an error withheld,
// or nu's row with --mu-only) is NaN, so what it touches has no error rather than a wrong one.
Eigen::Matrix3d law_covariance(const json& cal) {
  Eigen::Matrix3d c = Eigen::Matrix3d::Constant(kNaN);
  if (!cal.contains("covariance") || !cal.at("covariance").contains("matrix")) return c;
  const json& m = cal.at("covariance").at("matrix");
  for (int a = 0; a < 3 && a < static_cast<int>(m.size()); ++a)
    for (int b = 0; b < 3 && b < static_cast<int>(m.at(a).size()); ++b)
      if (m.at(a).at(b).is_number()) c(a, b) = m.at(a).at(b).get<double>();
  return c;
}

}  // namespace

MuCSource mu_c_source_from_calibration(const std::string& label, const std::string& data, const json& cal,
                                       const std::string& file) {
  CalibrationSummary s;
  try {
    s = CalibrationSummary::from_json(cal);
  } catch (const InputError& e) {
    throw InputError(fmt::format("'{}': {}", file, e.what()));
  }
  // A law the whole-profile fit moved does not rest on the points marked in_mu_fit: its "I
  // range" would be a claim the file does not support.
  for (const LawParameter* p : {&s.mu_c, &s.b, &s.alpha})
    if (p->method == "nonlinear")
      throw InputError(
          fmt::format("'{}': its mu(I) law is the whole-profile fit's (\"method\": \"nonlinear\"), not a fit "
                      "of mu(I) points: "
                      "the mu_c table needs a calibration whose law is the mu(I) fit",
                      file));
  MuCSource r;
  r.label = label, r.data = data.empty() ? label : data, r.file = file;
  r.kind = MuCRowKind::MuFit;
  r.mu_c = s.mu_c, r.b = s.b, r.alpha = s.alpha;
  r.alpha_fixed = s.alpha.fixed.value_or(false);
  r.covariance = law_covariance(cal);
  if (r.alpha_fixed) {  // a fixed exponent has no variance: its row and column are exactly 0
    r.covariance.row(2).setZero();
    r.covariance.col(2).setZero();
  }
  if (!cal.contains("profiles") || !cal.at("profiles").is_array())
    throw InputError(fmt::format("'{}': missing key 'profiles'", file));
  for (const json& p : cal.at("profiles")) {
    if (!p.value("in_mu_fit", false)) continue;
    MuPoint m;
    m.I = number_or_nan(p, "I"), m.I_err = number_or_nan(p, "I_err");
    m.mu = number_or_nan(p, "mu"), m.mu_err = number_or_nan(p, "mu_err");
    m.source = p.value("source", "");
    if (!(m.I > 0) || !std::isfinite(m.mu))
      throw InputError(fmt::format("'{}': profile '{}' is in the mu(I) fit without a finite I > 0 and mu",
                                   file, m.source));
    r.points.push_back(std::move(m));
  }
  if (r.points.empty())
    throw InputError(
        fmt::format("'{}': no profile has \"in_mu_fit\": true (no mu(I) points to tabulate)", file));
  return r;
}

MuCSource mu_c_source_from_threshold(const std::string& label, const json& fit, const std::string& file) {
  if (!fit.contains("gradient") || !fit.at("gradient").is_object())
    throw InputError(fmt::format("'{}': missing key 'gradient' (a threshold_fit.json has one)", file));
  const json& g = fit.at("gradient");
  if (!g.contains("mu_c") || !g.at("mu_c").is_object())
    throw InputError(fmt::format("'{}': missing key 'gradient.mu_c'", file));
  MuCSource r;
  r.label = label, r.data = label, r.file = file;
  r.kind = MuCRowKind::Threshold;
  r.mu_c = {number_or_nan(g.at("mu_c"), "value"), number_or_nan(g.at("mu_c"), "error")};
  if (!std::isfinite(r.mu_c.value))
    throw InputError(fmt::format("'{}': key 'gradient.mu_c.value' must be a finite number", file));
  for (const json& b : fit.value("brackets", json::array())) {
    const double h = number_or_nan(b, "h");
    if (!std::isfinite(h)) continue;
    r.h_min = std::isfinite(r.h_min) ? std::min(r.h_min, h) : h;
    r.h_max = std::isfinite(r.h_max) ? std::max(r.h_max, h) : h;
    ++r.brackets;
  }
  return r;
}

MuAt mu_c_row_at(const MuCSource& row, const std::string& data, double I) {
  MuAt a;
  a.data = data, a.I = I;
  if (row.kind == MuCRowKind::Threshold) {
    a.mu = row.mu_c, a.lower_bound = true;
    return a;
  }
  const double Ia = std::pow(I, row.alpha.value);
  a.mu.value = row.mu_c.value + row.b.value * Ia;
  const Eigen::Vector3d g(1.0, Ia, row.b.value * Ia * std::log(I));
  const double var = g.dot(row.covariance * g);  // NaN when an entry it needs is unknown
  a.mu.error = var >= 0 ? std::sqrt(var) : kNaN;
  return a;
}

MuCTable build_mu_c_table(const std::vector<MuCSource>& rows) {
  if (rows.empty()) throw InputError("mu_c table: no rows");
  std::set<std::string> labels;
  for (const auto& r : rows)
    if (!labels.insert(r.label).second)
      throw InputError(fmt::format("mu_c table: label '{}' given twice", r.label));
  MuCTable t;
  // A data set's lowest point: the lowest I any of its rows fitted.
  for (const auto& r : rows) {
    const std::string name = r.data.empty() ? r.label : r.data;
    auto it =
        std::find_if(t.data_sets.begin(), t.data_sets.end(), [&](const auto& d) { return d.name == name; });
    for (const auto& p : r.points) {
      if (it == t.data_sets.end()) {
        t.data_sets.push_back({name, p});
        it = std::prev(t.data_sets.end());
      } else if (!it->lowest || p.I < it->lowest->I) {
        it->lowest = p;
      }
    }
  }
  for (const auto& r : rows) {
    MuCTableRow row;
    row.source = r;
    for (const auto& p : r.points) {
      row.I_min = std::isfinite(row.I_min) ? std::min(row.I_min, p.I) : p.I;
      row.I_max = std::isfinite(row.I_max) ? std::max(row.I_max, p.I) : p.I;
    }
    const std::string name = r.data.empty() ? r.label : r.data;
    for (const auto& d : t.data_sets) {
      if (d.name == name) row.lowest_measured = d.lowest;
      row.at.push_back(mu_c_row_at(r, d.name, d.lowest->I));
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

json mu_c_table_json(const MuCTable& t) {
  json data_sets = json::array();
  for (const auto& d : t.data_sets)
    data_sets.push_back({{"name", d.name}, {"lowest_I", point_json(d.lowest)}});
  json rows = json::array();
  for (const auto& row : t.rows) {
    const MuCSource& s = row.source;
    const bool threshold = s.kind == MuCRowKind::Threshold;
    json at = json::array();
    for (const auto& a : row.at)
      at.push_back({{"data", a.data},
                    {"I", a.I},
                    {"value", number_or_null(a.mu.value)},
                    {"error", number_or_null(a.mu.error)},
                    {"bound", a.lower_bound ? "lower" : "exact"}});
    json alpha = estimate_json(s.alpha);
    alpha["fixed"] = s.alpha_fixed;
    json r = {{"label", s.label},
              {"data", s.data.empty() ? s.label : s.data},
              {"kind", threshold ? "threshold_fit" : "mu_fit"},
              {"file", s.file},
              {"mu_c", estimate_json(s.mu_c)},
              {"b", threshold ? json(nullptr) : estimate_json(s.b)},
              {"alpha", threshold ? json(nullptr) : alpha},
              {"fitted_points", s.points.size()},
              {"I_range", threshold ? json(nullptr) : json::array({row.I_min, row.I_max})},
              {"lowest_I_measured", point_json(row.lowest_measured)},
              {"mu_at_lowest_I", at}};
    if (threshold)
      r["h_range"] = {
          {"min", number_or_null(s.h_min)}, {"max", number_or_null(s.h_max)}, {"brackets", s.brackets}};
    rows.push_back(std::move(r));
  }
  return {
      {"note",
       "mu_c of each calibration with the I range of its fitted points, its data set's lowest measured I, "
       "and every row's mu(I) = mu_c + b I^alpha at every data set's lowest I (error from the law's "
       "covariance); a threshold fit rests on flows at I -> 0 (its h_range) and bounds mu(I) from below "
       "(docs/nu_estimators.md#mu-c-table)"},
      {"data_sets", data_sets},
      {"rows", rows}};
}

}  // namespace nlrheo::calibration
