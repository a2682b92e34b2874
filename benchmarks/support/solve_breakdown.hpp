#pragma once
// Where the time of a cold 1D solve goes, from the public pieces Solver1D is made of
// (construction, initial guess, Newton1D set-up, SNESSolve), against one residual, one Jacobian
// and one tridiagonal solve: the accuracy study's "breakdown" table.
#include <filesystem>
#include <string>
#include <vector>

#include "nlrheo/scene/scene.hpp"

namespace nlrheo::bench {

struct Breakdown {
  std::string scheme;
  long n = 0;
  int iterations = 0;
  double construct = 0, guess = 0, newton_ctor = 0, newton_solve = 0;  // medians, seconds
  double residual = 0, jacobian = 0, tridiagonal_solve = 0;            // one evaluation each
};

// Medians of repeated timings, about `budget` seconds in all.
Breakdown breakdown(const Scene& scene, const std::string& scheme, double budget);

// Prints the table (microseconds, with the "bare" Newton cost iterations x (residual + Jacobian +
// tridiagonal solve) + one residual) and writes <out>/accuracy_cost_breakdown.csv.
void report_breakdowns(const std::vector<Breakdown>& parts, const std::filesystem::path& out);

}  // namespace nlrheo::bench
