// The joint calibration's inputs; see include/nlrheo/estimators/joint_inputs.hpp.
#include "nlrheo/estimators/joint_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

namespace nlrheo {
namespace {
using nlohmann::json;

json read_joint_json_impl(const std::string& flag, const std::string& file) {
  std::ifstream f(file);
  if (!f) throw InputError(fmt::format("{} {}: cannot be read", flag, file));
  try {
    return json::parse(f);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{} {}: not readable JSON ({})", flag, file, e.what()));
  }
}

/// The number at a dotted key ("ngf.mu_s"), or its "value" when the key holds {value, error}.
double value_at(const std::string& flag, const std::string& file, const json& j, const std::string& key) {
  const json* p = &j;
  std::string path;
  for (std::size_t a = 0; a <= key.size();) {
    const std::size_t b = std::min(key.find('.', a), key.size());
    const std::string part = key.substr(a, b - a);
    path += (path.empty() ? "" : ".") + part;
    if (!p->is_object() || !p->contains(part))
      throw InputError(fmt::format("{} {}: no key {}", flag, file, path));
    p = &(*p)[part];
    a = b + 1;
  }
  if (p->is_object() && p->contains("value")) p = &(*p)["value"];
  if (!p->is_number()) throw InputError(fmt::format("{} {}: {} is not a number", flag, file, key));
  return p->get<double>();
}

/// The points the uniform-shear calibration fitted (profiles with in_mu_fit), sigma by its own
/// effective variance: mu_err and I_err through the slope of its fitted law.
std::vector<JointMuPoint> read_mu_points_impl(const std::string& flag, const std::string& file) {
  const json j = read_joint_json_impl(flag, file);
  const double b = value_at(flag, file, j, "b"), alpha = value_at(flag, file, j, "alpha");
  if (!j.contains("profiles") || !j["profiles"].is_array())
    throw InputError(fmt::format("{} {}: no profiles array (not a calibration.json)", flag, file));
  std::vector<JointMuPoint> out;
  for (const auto& p : j["profiles"]) {
    if (!p.value("in_mu_fit", false)) continue;
    auto num = [&](const char* k) {
      if (!p.contains(k) || !p[k].is_number())
        throw InputError(
            fmt::format("{} {}: profile {} has no number {}", flag, file, p.value("source", "?"), k));
      return p[k].get<double>();
    };
    const double I = num("I"),
                 sigma = std::hypot(num("mu_err"), alpha * b * std::pow(I, alpha - 1) * num("I_err"));
    out.push_back({I, num("mu"), sigma, p.value("source", "")});
  }
  if (out.empty())
    throw InputError(fmt::format("{} {}: no profile entered its mu(I) fit (in_mu_fit)", flag, file));
  return out;
}

std::vector<calibration::StoppingBracket> read_brackets_impl(const std::string& flag, const std::string& file,
                                                             double& sigma) {
  const json j = read_joint_json_impl(flag, file);
  if (!j.contains("brackets") || !j["brackets"].is_array() || !j.contains("sigma_deg") ||
      !j["sigma_deg"].is_number())
    throw InputError(fmt::format("{} {}: needs brackets and sigma_deg (a threshold_fit.json)", flag, file));
  sigma = j["sigma_deg"].get<double>();
  std::vector<calibration::StoppingBracket> out;
  for (const auto& b : j["brackets"]) {
    calibration::StoppingBracket k;
    auto num = [&](const char* key) {
      return b.contains(key) && b[key].is_number() ? b[key].get<double>() : std::nan("");
    };
    k.h = num("h"), k.theta_stopped = num("theta_stopped"), k.theta_flowing = num("theta_flowing");
    k.label = b.value("label", "");
    out.push_back(k);
  }
  return out;
}

}  // namespace

json read_joint_json(const std::string& who, const std::string& file) {
  return read_joint_json_impl(who, file);
}

std::vector<JointMuPoint> read_joint_mu_points(const std::string& who, const std::string& file) {
  return read_mu_points_impl(who, file);
}

std::vector<calibration::StoppingBracket> read_joint_brackets(const std::string& who, const std::string& file,
                                                              double& sigma_deg) {
  return read_brackets_impl(who, file, sigma_deg);
}

std::vector<double> joint_start(const std::string& who, const std::string& file, const json& cal,
                                JointModel model) {
  if (model == JointModel::Gradient)
    return {value_at(who, file, cal, "mu_c"), value_at(who, file, cal, "b"),
            value_at(who, file, cal, "alpha"), value_at(who, file, cal, "nu")};
  return {value_at(who, file, cal, "ngf.mu_s"), value_at(who, file, cal, "ngf.b"),
          value_at(who, file, cal, "ngf.A")};
}

}  // namespace nlrheo
