#pragma once
// Grid sequencing for the 2D Newton solve (docs/numerics.md#grid-sequencing): the scene's field
// on coarser grids by injection, and a coarse solution carried to the next finer grid.
#include <vector>

#include "nlrheo/scene/scene2d.hpp"

namespace nlrheo {

/// The field on the grids of every other node, coarsest first, down to `min_intervals` per
/// direction. A direction is halved while its interval count is even and stays >= min_intervals;
/// the other keeps its nodes. Empty when neither direction can be halved. Every field is the fine
/// one sampled at the coarse nodes (P, mu_a, Y, direction, the fixed side values), which is what
/// the scene itself gives there: its stress is nodal.
std::vector<StressField2D> coarse_fields(const StressField2D& fine, int min_intervals);

/// The field on every other node of `fine` in the directions flagged (coarse node i is fine
/// node 2i), sampled as coarse_fields does: the grids of a DMDA coarsened by two.
StressField2D halve_field(const StressField2D& fine, bool in_x, bool in_z);

/// ln I of `coarse` interpolated bilinearly onto `fine` (whose nodes include the coarse ones);
/// fine nodes with a fixed value take it.
std::vector<double> prolong_log_I(const StressField2D& coarse, const std::vector<double>& s,
                                  const StressField2D& fine);

}  // namespace nlrheo
