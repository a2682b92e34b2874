#pragma once
// Timing helpers shared by the benchmarks: wall and CPU clocks, medians, repeat-until-budget.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

namespace nlrheo::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU time of this process: less sensitive than wall time to other jobs on the machine.
inline double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// Repeats `f` (returns seconds) until `budget` is spent, at least `min_reps` and at most
// `max_reps` times; returns the samples.
template <class F>
std::vector<double> repeat(F&& f, double budget, int min_reps, int max_reps) {
  std::vector<double> t;
  double spent = 0;
  while (static_cast<int>(t.size()) < max_reps && (static_cast<int>(t.size()) < min_reps || spent < budget)) {
    t.push_back(f());
    spent += t.back();
  }
  return t;
}

}  // namespace nlrheo::bench
