#include "nlrheo/solvers/grid_sequence2d.hpp"

#include <cmath>

namespace nlrheo {

namespace {

int intervals(int n, bool periodic) { return periodic ? n : n - 1; }

}  // namespace

StressField2D halve_field(const StressField2D& f, bool in_x, bool in_z) {
  StressField2D c;
  c.L_x = f.L_x, c.L_z = f.L_z, c.periodic_x = f.periodic_x, c.periodic_z = f.periodic_z;
  const int sx = in_x ? 2 : 1, sz = in_z ? 2 : 1;
  c.n_x = in_x ? intervals(f.n_x, f.periodic_x) / 2 + (f.periodic_x ? 0 : 1) : f.n_x;
  c.n_z = in_z ? intervals(f.n_z, f.periodic_z) / 2 + (f.periodic_z ? 0 : 1) : f.n_z;
  c.h_x = f.h_x * sx, c.h_z = f.h_z * sz;
  c.x.resize(c.n_x), c.z.resize(c.n_z);
  for (int i = 0; i < c.n_x; ++i) c.x[i] = f.x[sx * i];
  for (int j = 0; j < c.n_z; ++j) c.z[j] = f.z[sz * j];
  auto sample = [&](const std::vector<double>& v, std::vector<double>& out) {
    if (v.empty()) return out.clear();
    out.resize(c.size());
    for (int j = 0; j < c.n_z; ++j)
      for (int i = 0; i < c.n_x; ++i) out[c.index(i, j)] = v[f.index(sx * i, sz * j)];
  };
  sample(f.P, c.P), sample(f.mu_a, c.mu_a), sample(f.Y, c.Y), sample(f.direction, c.direction);
  sample(f.s_fixed, c.s_fixed);
  return c;
}

std::vector<StressField2D> coarse_fields(const StressField2D& fine, int min_intervals) {
  std::vector<StressField2D> levels;
  const StressField2D* f = &fine;
  while (true) {
    const int mx = intervals(f->n_x, f->periodic_x), mz = intervals(f->n_z, f->periodic_z);
    const bool in_x = mx % 2 == 0 && mx / 2 >= min_intervals;
    const bool in_z = mz % 2 == 0 && mz / 2 >= min_intervals;
    if (!in_x && !in_z) break;
    levels.push_back(halve_field(*f, in_x, in_z));  // halve_field reads *f before push_back may move it
    f = &levels.back();
  }
  return {levels.rbegin(), levels.rend()};
}

std::vector<double> prolong_log_I(const StressField2D& c, const std::vector<double>& s,
                                  const StressField2D& f) {
  const int sx = c.n_x == f.n_x ? 1 : 2, sz = c.n_z == f.n_z ? 1 : 2;
  std::vector<double> out(f.size());
  auto at = [&](int ic, int jc) {
    if (c.periodic_x) ic %= c.n_x;
    if (c.periodic_z) jc %= c.n_z;
    return s[c.index(ic, jc)];
  };
  for (int j = 0; j < f.n_z; ++j)
    for (int i = 0; i < f.n_x; ++i) {
      const std::size_t k = f.index(i, j);
      if (!std::isnan(f.s_fixed[k])) {
        out[k] = f.s_fixed[k];
        continue;
      }
      const int ic = i / sx, jc = j / sz;
      const bool mid_x = i % sx != 0, mid_z = j % sz != 0;
      // Linear along each halved direction, between the two coarse nodes around (i, j).
      auto row = [&](int jj) { return mid_x ? 0.5 * (at(ic, jj) + at(ic + 1, jj)) : at(ic, jj); };
      out[k] = mid_z ? 0.5 * (row(jc) + row(jc + 1)) : row(jc);
    }
  return out;
}

}  // namespace nlrheo
