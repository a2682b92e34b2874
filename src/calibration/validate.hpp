#pragma once
/// Input checks shared by the fits (internal). Every failure is an InputError naming the
/// function, the argument and the rule.
#include <cmath>
#include <cstddef>
#include <span>
#include <sstream>
#include <string>

#include "nlrheo/core/error.hpp"

namespace nlrheo::calibration::internal {

[[noreturn]] inline void fail(const std::string& fn, const std::string& what) {
  throw InputError(fn + ": " + what);
}

inline void same_length(const std::string& fn, const char* a, std::size_t na, const char* b, std::size_t nb) {
  if (na != nb) {
    std::ostringstream os;
    os << a << " has " << na << " entries, " << b << " has " << nb << ": lengths must match";
    fail(fn, os.str());
  }
}

inline void all_finite(const std::string& fn, const char* name, std::span<const double> x) {
  for (std::size_t k = 0; k < x.size(); ++k)
    if (!std::isfinite(x[k])) {
      std::ostringstream os;
      os << name << "[" << k << "] = " << x[k] << ": must be finite";
      fail(fn, os.str());
    }
}

inline void all_positive(const std::string& fn, const char* name, std::span<const double> x) {
  for (std::size_t k = 0; k < x.size(); ++k)
    if (!(std::isfinite(x[k]) && x[k] > 0)) {
      std::ostringstream os;
      os << name << "[" << k << "] = " << x[k] << ": must be finite and > 0";
      fail(fn, os.str());
    }
}

/// sigma: empty (unweighted) or same length as the data and all > 0.
inline void sigmas(const std::string& fn, const char* name, std::span<const double> s, const char* data_name,
                   std::size_t n) {
  if (s.empty()) return;
  same_length(fn, name, s.size(), data_name, n);
  all_positive(fn, name, s);
}

inline void enough_points(const std::string& fn, std::size_t n, std::size_t need, const std::string& which) {
  if (n < need) {
    std::ostringstream os;
    os << n << " " << which << ": need at least " << need;
    fail(fn, os.str());
  }
}

}  // namespace nlrheo::calibration::internal
