// mu_c side by side in an incline group's report (nlrheo/pipeline/mu_c_report.hpp).
#include "nlrheo/pipeline/mu_c_report.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlrheo/calibration/mu_c_table.hpp"
#include "nlrheo/core/error.hpp"
#include "nlrheo/core/version.hpp"
#include "nlrheo/io/output.hpp"

namespace nlrheo::pipeline {

namespace {
using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double num(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : kNaN;
}

std::string pm(double v, double e, int digits) {
  if (!std::isfinite(v)) return "–";
  if (!std::isfinite(e)) return fmt::format("{:.{}f}", v, digits);
  return fmt::format("{:.{}f} ± {:.{}f}", v, digits, e, digits);
}

json read_json(const std::filesystem::path& p) {
  std::ifstream f(p);
  if (!f) throw InputError(fmt::format("{}: cannot open", p.string()));
  try {
    return json::parse(f);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: not readable JSON ({})", p.string(), e.what()));
  }
}

std::string point_text(const json& p) {
  if (!p.is_object()) return "–";
  return fmt::format("I = {:.2e} ± {:.1e}: mu = {}", num(p, "I"), num(p, "I_err"),
                     pm(num(p, "mu"), num(p, "mu_err"), 4));
}
}  // namespace

json incline_mu_c_table(const CampaignGroup& g, const json& threshold_fit,
                        const std::filesystem::path& group_dir) {
  std::vector<calibration::MuCSource> rows;
  for (const auto& e : g.mu_c_table)
    rows.push_back(calibration::mu_c_source_from_calibration(e.label, e.data, read_json(e.calibration),
                                                             e.calibration.string()));
  // The threshold row is this group's own fit, named as the file the group writes beside
  // mu_c_table.json (a name relative to it: the folder may be moved, as the committed data are).
  if (!threshold_fit.contains("error"))
    rows.push_back(calibration::mu_c_source_from_threshold(fmt::format("{}, stopping angles", g.name),
                                                           threshold_fit, "threshold_fit.json"));
  json out = calibration::mu_c_table_json(calibration::build_mu_c_table(rows));
  out["program"] = {{"version", kVersion}, {"git_revision", kGitRevision}};
  if (!group_dir.empty()) io::write_file_atomic(group_dir / "mu_c_table.json", io::to_json_text(out));
  return out;
}

void mu_c_table_detail(std::ostringstream& md, const json& t) {
  md << "\nmu_c side by side (mu_c_table.json; docs/nu_estimators.md#mu-c-table): each law's mu_c, the I "
        "range of the points it was fitted to, and the lowest I measured in its data (the lowest fitted "
        "point of any law of the same runs); a threshold fit rests on layers that stop, flows at I -> 0:\n\n"
     << "| law | mu_c | b | alpha | fitted points, I range | lowest I measured, mu there |\n"
     << "| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& r : t.at("rows")) {
    const bool threshold = r.value("kind", "") == "threshold_fit";
    std::string range, b = "–", alpha = "–";
    if (threshold) {
      const auto& h = r.at("h_range");
      range = fmt::format("I -> 0: {} stopping brackets, h = {:.3g} ... {:.3g} d", h.value("brackets", 0),
                          num(h, "min"), num(h, "max"));
    } else {
      range = fmt::format("{}, {:.2e} ... {:.2e}", r.value("fitted_points", 0),
                          r.at("I_range")[0].get<double>(), r.at("I_range")[1].get<double>());
      b = pm(num(r.at("b"), "value"), num(r.at("b"), "error"), 3);
      alpha = r.at("alpha").value("fixed", false)
                  ? fmt::format("{:g} (fixed)", num(r.at("alpha"), "value"))
                  : pm(num(r.at("alpha"), "value"), num(r.at("alpha"), "error"), 2);
    }
    md << fmt::format("| {} | {} | {} | {} | {} | {} |\n", r.value("label", ""),
                      pm(num(r.at("mu_c"), "value"), num(r.at("mu_c"), "error"), 4), b, alpha, range,
                      point_text(r.at("lowest_I_measured")));
  }
  const auto& sets = t.at("data_sets");
  if (sets.empty()) return;
  md << "\nEach law's mu(I) at each data set's lowest measured I (error from the law's covariance; a "
        "threshold fit gives the lower bound mu(I) >= mu_c), and the mu measured there:\n\n| law |";
  for (const auto& d : sets)
    md << fmt::format(" {} (I = {:.2e} ± {:.1e}) |", d.value("name", ""), num(d.at("lowest_I"), "I"),
                      num(d.at("lowest_I"), "I_err"));
  md << "\n| --- |";
  for (std::size_t k = 0; k < sets.size(); ++k) md << " --- |";
  md << "\n";
  for (const auto& r : t.at("rows")) {
    md << fmt::format("| {} |", r.value("label", ""));
    for (const auto& a : r.at("mu_at_lowest_I"))
      md << fmt::format(" {}{} |", a.value("bound", "") == "lower" ? "≥ " : "",
                        pm(num(a, "value"), num(a, "error"), 4));
    md << "\n";
  }
  md << "| measured |";
  for (const auto& d : sets)
    md << fmt::format(" {} |", pm(num(d.at("lowest_I"), "mu"), num(d.at("lowest_I"), "mu_err"), 4));
  md << "\n";
}

}  // namespace nlrheo::pipeline
