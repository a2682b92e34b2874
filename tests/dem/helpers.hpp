#pragma once
// Small builders of DEM states for the tests.
#include <vector>

#include "nlrheo/dem/system.hpp"

namespace nlrheo::dem::testing {

struct Grain {
  double x, z, r, vx = 0, vz = 0, w = 0;
  GrainType type = GrainType::kFree;
};

/// State from a list of grains (free grains must come first, then bottom, then top wall).
inline State make_state(const std::vector<Grain>& grains, double Lx, double Lz = 0) {
  State s;
  s.Lx = Lx;
  s.Lz = Lz;
  for (const auto& g : grains) {
    s.x.push_back(g.x);
    s.z.push_back(g.z);
    s.r.push_back(g.r);
    s.vx.push_back(g.vx);
    s.vz.push_back(g.vz);
    s.w.push_back(g.w);
    s.type.push_back(g.type);
    if (g.type == GrainType::kFree) ++s.n_free;
    if (g.type == GrainType::kBottomWall) ++s.n_bottom;
    if (g.type == GrainType::kTopWall) ++s.n_top;
  }
  const std::size_t n = grains.size();
  s.fx.assign(n, 0);
  s.fz.assign(n, 0);
  s.tq.assign(n, 0);
  return s;
}

}  // namespace nlrheo::dem::testing
