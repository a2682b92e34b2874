#pragma once
/// The non-local model that the bulk_creep fit solves across the bulk (bulk_creep_fit.hpp;
/// docs/nu_estimators.md). The fit itself (data windows, parameters, Levenberg-Marquardt,
/// errors, the mu(I) propagation, the combination over runs) is the same for every model; a
/// model only says how its one non-local parameter `a` and the two edge rates become a scene:
///
///   gradient  a = nu:  Y = mu(I)/mu_c (1 - nu d^2 I''/I), Dirichlet I at the bulk edges
///   ngf       a = A:   A^2 g'' = |mu - mu_s| (g - g_loc), gamma_dot = g mu (solvers/ngf1d.hpp),
///                      Dirichlet g at the edges, g = I sqrt(P)/mu there (the edge rate I is the
///                      fit's nuisance parameter for both models: the same start values and
///                      the same meaning, gamma_dot = I sqrt(P)/d at the edge)
///
/// The local law is a PowerLaw for both: NGF's mu_s + b I is PowerLaw{mu_s, b, 1} (alpha must be
/// 1), so the fit's free bulk rate above yield (mu_c' = tau/P_b - b I_b^alpha) is mu_s' = tau/P_b -
/// b I_b for NGF: the bulk's g_loc is then that of I_b, and xi = A/sqrt(b I_b) there.
#include <string>

#include "nlrheo/rheology/friction_law.hpp"
#include "nlrheo/scene/scene.hpp"

namespace nlrheo {

class BulkLaw {
 public:
  virtual ~BulkLaw() = default;
  /// The non-local parameter's name in results and messages: "nu" or "A".
  virtual const char* parameter() const = 0;
  /// The model in words, for the estimator's method string.
  virtual const char* description() const = 0;
  /// The wall variable that the edge rates set: "I" or "g".
  virtual const char* edge_variable() const = 0;
  /// Completes `s` (a shear cell on the bulk with its P table, Y_b and n already set) with the
  /// rheology of local law `law` and parameter a, and Dirichlet walls at the edge rates I_lo,
  /// I_hi (I at z = -L, +L). Returns why that scene cannot be solved (a <= 0, a too small for
  /// the grid, ...), or an empty string.
  virtual std::string set_up(Scene& s, const PowerLaw& law, double a, double I_lo, double I_hi) const = 0;
};

/// The I-gradient law (parameter nu).
const BulkLaw& gradient_bulk_law();
/// Kamrin's NGF (parameter A; mu_s, b = law.mu_c, law.b; law.alpha must be 1).
const BulkLaw& ngf_bulk_law();

}  // namespace nlrheo
