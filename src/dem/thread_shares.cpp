// Thread shares of a step's phases (thread_shares.hpp).
#include "thread_shares.hpp"

#include <algorithm>

namespace nlrheo::dem::detail {

// Equal work by the model cost, corrected by each thread's measured rate: a core that did its
// model cost in less time since the last rebuild gets more (another job on the other core, or a
// model that is off, would otherwise leave one thread waiting at every barrier). The end phase
// cuts at multiples of kChunk grains, the gather's chunks, so threads rarely write into one
// cache line.
void balance(Shares& S, int threads, const std::vector<double>& cost, double cost_thread0,
             std::size_t grain) {
  const int nt = threads;
  const std::size_t nf = cost.size();
  S.split.assign(static_cast<std::size_t>(nt) + 1, nf);
  S.split[0] = 0;
  if (nt == 1) return;
  const std::size_t ntu = static_cast<std::size_t>(nt);
  bool measured = true;
  for (std::size_t t = 0; t < ntu; ++t) measured = measured && S.busy[t].v > 0 && S.cost[t] > 0;
  if (measured) {
    double mean = 0;
    for (std::size_t t = 0; t < ntu; ++t) mean += S.cost[t] / S.busy[t].v / nt;
    for (std::size_t t = 0; t < ntu; ++t) {
      // Smoothed, and kept within a factor 4 of the mean (a thread descheduled for a while
      // must not lose all its work).
      const double r = std::clamp(S.cost[t] / S.busy[t].v / mean, 0.25, 4.0);
      S.rate[t] = 0.5 * S.rate[t] + 0.5 * r;
    }
  }
  for (auto& b : S.busy) b.v = 0;
  std::vector<double> target(ntu + 1, 0.0);  // cumulative fractions of the total cost
  for (std::size_t t = 0; t < ntu; ++t) target[t + 1] = target[t] + S.rate[t];
  for (auto& v : target) v /= target[ntu];
  double total = cost_thread0;
  for (std::size_t i = 0; i < nf; ++i) total += cost[i];
  double acc = cost_thread0;
  std::size_t t = 1;
  for (std::size_t i = 0; i < nf && t < ntu; ++i) {
    acc += cost[i];
    while (t < ntu && acc >= total * target[t]) {
      S.split[t] = std::min(nf, (i + 1 + grain - 1) / grain * grain);
      ++t;
    }
  }
  for (std::size_t u = 1; u <= ntu; ++u) S.split[u] = std::max(S.split[u], S.split[u - 1]);
  for (std::size_t u = 0; u < ntu; ++u) {
    double c = u == 0 ? cost_thread0 : 0.0;
    for (std::size_t i = S.split[u]; i < S.split[u + 1]; ++i) c += cost[i];
    S.cost[u] = c;
  }
}

}  // namespace nlrheo::dem::detail
