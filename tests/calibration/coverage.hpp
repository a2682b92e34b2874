#pragma once
// Two-sigma coverage counter for the seeded-noise tests.
//
// Seeds: kSeeds = 400 (not 100). With correct errors the 2-sigma coverage is 95.4 % (Gaussian)
// or ~94 % (Student-t at dof ~ 30, errors from the scatter); over 100 seeds the binomial
// spread is 2.3 %, so "at least 90 % of 100" fails by chance in ~3-5 % of cases per quantity,
// which over the ~40 checked quantities would make the suite fail on some seed choices.
// Over 400 seeds (spread 1.2 %) a 90 % floor is 3.5 sigma below the expected value, yet
// errors underestimated by 15 % (coverage ~88 %) are caught. The first 100 seeds are reported
// as well.
#include <cmath>
#include <cstdio>

namespace nlrheo_test {

constexpr int kSeeds = 400;

struct Coverage {
  int n = 0, in = 0, in_first100 = 0, n_pull = 0;
  double pull2 = 0;
  void add(int seed, bool inside) {
    ++n;
    in += inside;
    if (seed < 100) in_first100 += inside;
  }
  /// pull = (estimate - truth) / error; a failed fit counts as a miss.
  void add_pull(int seed, bool converged, double pull) {
    add(seed, converged && std::abs(pull) <= 2);
    if (converged && std::isfinite(pull)) {
      ++n_pull;
      pull2 += pull * pull;
    }
  }
  double fraction() const { return n ? static_cast<double>(in) / n : 0.0; }
  /// rms pull: ~1 when the errors are right; catches over-estimated errors too.
  double rms_pull() const { return n_pull ? std::sqrt(pull2 / n_pull) : 0.0; }
};

}  // namespace nlrheo_test
