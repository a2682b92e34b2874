#pragma once
/// The joint calibration's inputs from the files the other estimators write (joint_fit.hpp;
/// docs/joint_fit.md): what `nlrheo calibrate --joint` and a campaign group's `joint_*` keys read.
/// Every reader throws InputError naming `who` (the flag or key), the file and what is missing.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlrheo/estimators/joint_fit.hpp"

namespace nlrheo {

/// The points a uniform-shear calibration.json fitted (profiles with in_mu_fit): I, mu, and
/// sigma = hypot(mu_err, slope I_err) with the slope of that calibration's own law (its
/// effective variance).
std::vector<JointMuPoint> read_joint_mu_points(const std::string& who, const std::string& file);
/// A threshold_fit.json's brackets; `sigma_deg` gets its scatter.
std::vector<calibration::StoppingBracket> read_joint_brackets(const std::string& who, const std::string& file,
                                                              double& sigma_deg);
/// A calibration.json's law as a start: gradient (mu_c, b, alpha, nu) at the top level, NGF
/// (ngf.mu_s, ngf.b, ngf.A).
std::vector<double> joint_start(const std::string& who, const std::string& file,
                                const nlohmann::json& calibration, JointModel model);
/// A JSON file (InputError "<who> <file>: ..." when it cannot be read or parsed).
nlohmann::json read_joint_json(const std::string& who, const std::string& file);

}  // namespace nlrheo
