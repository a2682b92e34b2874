#pragma once
// How the free grains are split among the threads of a team, one split per phase of a step.
//
// Each phase (the pair phase: pair forces and forcing terms; the end phase: gather, body forces,
// kicks and drift, plus the walls on thread 0) is balanced on its own: one split balancing the
// sum left each thread idle ~1 us per step at one of the barriers (thread 0's end phase, with
// the walls, was longer, so thread 1 got more pairs). Results never depend on the shares: every
// sum is taken in an order fixed by the neighbour list, whoever computes it.
#include <cstddef>
#include <vector>

namespace nlrheo::dem::detail {

// A double on a cache line of its own (per-thread scratch: no false sharing).
struct alignas(64) Slot {
  double v = 0;
};

// One phase's shares: the cuts (split[t] .. split[t+1] is thread t's), each thread's seconds at
// work in the phase since the last rebuild (written by the step loop), the model cost of its
// share, and its measured rate (model cost per second, smoothed).
struct Shares {
  std::vector<std::size_t> split;
  std::vector<Slot> busy;
  std::vector<double> cost, rate;
};

// New cuts of S among `threads` threads for free grains 0 .. nf-1 with model cost cost[i]
// (plus cost_thread0 for thread 0), corrected by each thread's measured rate; cuts at multiples
// of `grain` or at nf. Resets the busy times.
void balance(Shares& S, int threads, const std::vector<double>& cost, double cost_thread0, std::size_t grain);

}  // namespace nlrheo::dem::detail
