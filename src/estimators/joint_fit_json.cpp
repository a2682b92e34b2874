// joint_fit.json and its Markdown tables; see include/nlrheo/estimators/joint_fit.hpp and
// docs/outputs.md#joint-fit.
#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "nlrheo/estimators/joint_fit.hpp"

namespace nlrheo {
namespace {
using nlohmann::json;

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json parameters_json(const JointFit& f) {
  json p = json::object();
  for (std::size_t j = 0; j < f.names.size(); ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    p[f.names[j]] = {{"value", number(f.value[i])},
                     {"error", f.held[j] ? json(nullptr) : number(f.error[i])},
                     {"held", f.held[j]},
                     {"why_held", f.held[j] ? json(f.why_held[j]) : json(nullptr)}};
  }
  return p;
}

json set_json(const JointSetResult& s) {
  json j = {{"present", s.present},
            {"fitted", s.fitted},
            {"points", s.points},
            {"chi2", s.present ? number(s.chi2) : json(nullptr)},
            {"chi2_per_point", s.present && s.points > 0 ? number(s.chi2 / s.points) : json(nullptr)}};
  if (s.set == JointSet::Incline && s.present) {
    j["inside"] = s.inside;
    j["wrong"] = s.points - s.inside;
    j["theta_stop_model"] = s.theta_model;
  }
  if (s.set == JointSet::BulkCreep && s.present) {
    j["runs"] = static_cast<int>(s.runs.size());
    j["converged"] = s.converged;
    json rows = json::array();
    for (const auto& r : s.runs)
      rows.push_back({{"run", r.source},
                      {"Y_b", r.Y_b},
                      {"above_yield", r.above_yield},
                      {"windows", r.windows},
                      {"chi2", number(r.chi2)},
                      {"I_edge", {number(r.I_lo), number(r.I_hi)}},
                      {"I_b", number(r.I_b)}});
    j["per_run"] = rows;
  }
  return j;
}

json fit_json(const JointFit& f) {
  json sets = json::object(), fitted = json::array();
  for (const auto& s : f.sets) sets[joint_set_name(s.set)] = set_json(s);
  for (int k = 0; k < kJointSets; ++k)
    if (f.fitted_sets[k]) fitted.push_back(joint_set_name(static_cast<JointSet>(k)));
  json corr = json::array();
  for (Eigen::Index i = 0; i < f.correlation.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < f.correlation.cols(); ++j) row.push_back(number(f.correlation(i, j)));
    corr.push_back(row);
  }
  return {{"parameters", parameters_json(f)},
          {"correlation", {{"names", f.names}, {"matrix", corr}}},
          {"fitted_on", fitted},
          {"sets", sets},
          {"chi2", number(f.chi2)},
          {"points", f.points},
          {"parameters_free", f.parameters},
          {"dof", f.dof},
          {"converged", f.converged},
          {"iterations", f.iterations},
          {"message", f.message}};
}

std::string value_text(const json& p) {
  if (!p["value"].is_number()) return "-";
  const double v = p["value"].get<double>();
  if (p["held"].get<bool>()) return fmt::format("{:.4g} (held)", v);
  return p["error"].is_number() ? fmt::format("{:.4g} ± {:.2g}", v, p["error"].get<double>())
                                : fmt::format("{:.4g}", v);
}

std::string misfit_text(const json& s) {
  if (!s["chi2"].is_number()) return "-";
  const double x = s["chi2"].get<double>();
  std::string t = fmt::format("{:.4g} on {} ({:.3g} per point)", x, s["points"].get<int>(),
                              x / std::max(1, s["points"].get<int>()));
  if (s.contains("wrong"))
    t += fmt::format(", {} of {} brackets missed", s["wrong"].get<int>(), s["points"].get<int>());
  return t;
}
}  // namespace

json joint_calibration_json(const JointCalibration& c) {
  json loo = json::array();
  for (const auto& r : c.leave_one_out) {
    const json w = fit_json(r.without);
    loo.push_back({{"held_out", joint_set_name(r.held_out)},
                   {"fitted_on", w["fitted_on"]},
                   {"law", w["parameters"]},
                   {"law_converged", r.without.converged},
                   {"misfit", set_json(r.misfit)},
                   {"alone", set_json(r.alone)},
                   {"alone_law", parameters_json(r.alone_fit)},
                   {"consistency", {{"chi2", number(r.consistency)}, {"dof", r.consistency_dof}}},
                   {"others_consistency",
                    {{"chi2", number(r.others_consistency)}, {"dof", r.others_consistency_dof}}}});
  }
  return {{"joint", fit_json(c.joint)}, {"leave_one_out", loo}};
}

std::string joint_fit_markdown(const json& jf) {
  std::ostringstream os;
  for (const char* key : {"gradient", "ngf"}) {
    if (!jf.contains(key)) continue;
    const json& m = jf[key];
    const json& joint = m["joint"];
    std::vector<std::string> names = joint["correlation"]["names"].get<std::vector<std::string>>();
    os << fmt::format(
        "**{}** ({}): one law for every set, chi2 = {:.4g} on {} points, {} free parameters "
        "(law and the bulk runs' edge and bulk rates), {}.\n\n",
        std::string(key) == "gradient" ? "Gradient law" : "NGF", fmt::join(names, ", "),
        joint["chi2"].get<double>(), joint["points"].get<int>(), joint["parameters_free"].get<int>(),
        joint["converged"].get<bool>() ? "converged"
                                       : "NOT CONVERGED (" + joint["message"].get<std::string>() + ")");
    os << "| fit |";
    for (const auto& n : names) os << " " << n << " |";
    os << "\n| --- |";
    for (std::size_t i = 0; i < names.size(); ++i) os << " --- |";
    os << "\n| joint |";
    for (const auto& n : names) os << " " << value_text(joint["parameters"][n]) << " |";
    os << "\n\n| data set | misfit under the joint law |\n| --- | --- |\n";
    for (const char* s : {"uniform_shear", "bulk_creep", "incline"})
      if (joint["sets"][s]["present"].get<bool>())
        os << "| " << s << " | " << misfit_text(joint["sets"][s]) << " |\n";
    os << "\nCorrelations of the joint law:";
    const json& cm = joint["correlation"]["matrix"];
    for (std::size_t i = 0; i < names.size(); ++i)
      for (std::size_t j = i + 1; j < names.size(); ++j)
        if (cm[i][j].is_number())
          os << fmt::format(" {}-{} {:.2f};", names[i], names[j], cm[i][j].get<double>());
    os << "\n\n| data set held out | law fitted without it | its misfit under that law | under its own fit "
          "alone | "
          "held out vs the others: chi2 / dof | the others among themselves |\n"
          "| --- | --- | --- | --- | --- | --- |\n";
    for (const auto& r : m["leave_one_out"]) {
      std::string law;
      for (const auto& n : names) law += (law.empty() ? "" : ", ") + n + " " + value_text(r["law"][n]);
      auto pg = [](const json& x) {  // dof 0: one other set, nothing to compare
        return x["chi2"].is_number() && x["dof"].get<int>() > 0
                   ? fmt::format("{:.3g} / {}", x["chi2"].get<double>(), x["dof"].get<int>())
                   : std::string("-");
      };
      os << fmt::format("| {} | {} | {} | {} | {} | {} |\n", r["held_out"].get<std::string>(), law,
                        misfit_text(r["misfit"]), misfit_text(r["alone"]), pg(r["consistency"]),
                        pg(r["others_consistency"]));
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace nlrheo
