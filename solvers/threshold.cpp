#include "nlrheo/solvers/threshold.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nlrheo {

std::size_t count_eigenvalues_below(const ThresholdProblem& p, double lambda) {
  // Row i of A, multiplied by w_i r_i h^2/nu-free scaling, is symmetric:
  //   S_ii = w_i (nu (r_{i+1/2} + r_{i-1/2})/h^2 + r_i (1 - Y_i - lambda)),  S_{i,i+1} = -nu r_{i+1/2}/h^2,
  // with w = 1/2 at a Neumann end (mirror ghost) and the no-flow end points dropped.
  const std::size_t n = p.Y.size();
  const std::size_t first = p.bottom == ThresholdEnd::NoFlow ? 1 : 0;
  const std::size_t last = p.top == ThresholdEnd::NoFlow ? n - 1 : n;  // exclusive
  const double k = p.nu / (p.h * p.h);
  auto radius = [&](double i2) {  // r at index i2/2 (half-points allowed)
    return p.r.empty() ? 1.0 : p.r.front() + 0.5 * i2 * p.h;
  };
  std::size_t negatives = 0;
  double d_prev = 0;
  for (std::size_t i = first; i < last; ++i) {
    const double rp = radius(2.0 * i + 1), rm = radius(2.0 * i - 1), ri = radius(2.0 * i);
    // The mirror ghost doubles the end row's coupling; w makes it symmetric (1/2 when planar).
    double w = 1.0;
    if (i == 0 && p.bottom == ThresholdEnd::Neumann) w = rp / (rp + rm);
    if (i + 1 == n && p.top == ThresholdEnd::Neumann) w = rm / (rp + rm);
    const double diag = w * (k * (rp + rm) + ri * (1 - p.Y[i] - lambda));
    const double off = k * (i == first ? 0.0 : radius(2.0 * i - 1));  // coupling to i-1
    double d = (i == first) ? diag : diag - off * off / d_prev;
    // An exact zero pivot: perturb by one ulp of the scale (standard Sturm-count practice).
    if (d == 0) d = -std::numeric_limits<double>::epsilon() * (2 * k + 1) * ri;
    if (d < 0) ++negatives;
    d_prev = d;
  }
  return negatives;
}

double lowest_eigenvalue(const ThresholdProblem& p) {
  auto [lo_it, hi_it] = std::minmax_element(p.Y.begin(), p.Y.end());
  double lo = 1 - *hi_it;
  // Upper bound: Gershgorin on the scaled operator (no-flow ends can push lambda above max(1 - Y)).
  double hi = 1 - *lo_it + 4 * p.nu / (p.h * p.h) * (p.r.empty() ? 1.0 : 2.0);
  if (p.nu == 0) return lo;
  lo -= 1e-12 * (1 + std::fabs(lo));
  for (int it = 0;
       it < 300 && hi - lo > 4 * std::numeric_limits<double>::epsilon() * (std::fabs(lo) + std::fabs(hi));
       ++it) {
    const double mid = 0.5 * (lo + hi);
    if (count_eigenvalues_below(p, mid) >= 1) hi = mid;
    else lo = mid;
  }
  return 0.5 * (lo + hi);
}

ThresholdProblem threshold_problem(const StressField1D& field, const Scene& scene) {
  ThresholdProblem tp;
  tp.Y = field.Y, tp.nu = scene.rheology.nu, tp.h = field.h, tp.r = field.r;
  tp.bottom = scene.bottom.type == BoundaryType::Neumann ? ThresholdEnd::Neumann : ThresholdEnd::NoFlow;
  tp.top = scene.top.type == BoundaryType::Neumann ? ThresholdEnd::Neumann : ThresholdEnd::NoFlow;
  return tp;
}

bool wall_imposes_flow(const BoundaryCondition& bc, const Rheology& rheology) {
  const double wall_value = rheology.is_ngf() ? bc.g : bc.I;
  return bc.type == BoundaryType::Local || (bc.type == BoundaryType::Dirichlet && wall_value > 0);
}

bool walls_impose_flow(const Scene& scene) {
  return wall_imposes_flow(scene.bottom, scene.rheology) || wall_imposes_flow(scene.top, scene.rheology);
}

}  // namespace nlrheo
