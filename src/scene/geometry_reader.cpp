#include <fmt/format.h>

#include "nlrheo/core/param_reader.hpp"
#include "nlrheo/core/value_ranges.hpp"
#include "nlrheo/scene/geometry.hpp"

namespace nlrheo {

// The sign rule first (its message as ever), then the range no physical scene leaves.
double GeometryReader::number(const char* name, std::optional<double> fallback, bool allow_zero,
                              const Range& range) {
  const std::string k = key(name);
  const NumberRule& sign = allow_zero ? rules::non_negative : rules::positive;
  return fallback ? p_.get(k, *fallback, sign, range) : p_.get(k, sign, range);
}

double GeometryReader::length(const char* name, std::optional<double> fallback, bool allow_zero) {
  return number(name, fallback, allow_zero, ranges::kLength);
}

double GeometryReader::scale(const char* name, std::optional<double> fallback, bool allow_zero) {
  return number(name, fallback, allow_zero, ranges::kScale);
}

void GeometryReader::stress_or_velocity(const char* stress_name, const char* velocity_name, double& Y) {
  const std::string Y_key = key(stress_name), U_key = key(velocity_name);
  const bool has_Y = p_.has(Y_key), has_U = p_.has(U_key);
  if (has_Y == has_U)
    p_.fail(has_Y ? U_key : Y_key,
            fmt::format("give exactly one of {} (stress control) and {} (velocity control)", Y_key, U_key));
  if (has_Y) {
    Y = p_.get(Y_key, rules::positive);
  } else {
    U_target_ = p_.get(U_key, rules::positive, ranges::kScale);
    Y = 1.2;  // a seed for the stress search
  }
}

void GeometryReader::below_mu_max(const char* name, double mu) const {
  if (mu >= mu_max_)
    fail(name, fmt::format("stress ratio {:.6g} reaches mu_2 = {}: no steady flow", mu, mu_max_));
}

void GeometryReader::fail(const char* name, const std::string& rule) const { p_.fail(key(name), rule); }

}  // namespace nlrheo
