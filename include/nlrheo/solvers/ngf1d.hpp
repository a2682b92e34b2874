#pragma once
/// The 1D solve of the nonlocal granular fluidity model (NGF; docs/physics.md#ngf).
///
/// For a given stress field the steady NGF equation is linear in the fluidity g:
///
///   A^2 g'' = k(z) (g - g_loc),   k = |mu - mu_s|   (xi^2 g'' = g - g_loc times |mu - mu_s|/A^2;
///                                                    the product form has no 0/0 at mu = mu_s),
///
/// so it is assembled once and solved directly by the one tridiagonal solver of the 1D layer
/// (solvers/tridiagonal.cpp): no Newton iteration. The schemes are those of the gradient model
/// on the same grid (discretization1d.hpp), with F = (k/A^2)(g - g_loc) in place of I g/nu:
///   second_order  g_{i+1} - 2 g_i + g_{i-1} = h^2 F_i
///   compact4      the same with h^2 (F_{i+1} + 10 F_i + F_{i-1})/12 (Numerov, fourth order)
///   compact6      compact4 plus the deferred correction (h^2/240) delta^4 F (sixth order): the
///                 rows stay tridiagonal and the correction, computed from the last g, is
///                 iterated to a fixed point (each pass one tridiagonal solve; it contracts by
///                 O(h^2 k/A^2) per pass)
///   annulus       the conservative polar Laplacian (1/r)(r g')', second order
/// Walls: dirichlet g (key g; 0 is a no-flow wall), local g = factor g_loc(wall stress),
/// neumann dg/dn = 0 by a mirror ghost (g_{-1} = g_1, with k and g_loc mirrored).
///
/// Threshold: with no wall imposing g > 0, g = 0 is a steady state too. Whether it is stable
/// is decided by the lowest eigenvalue of the linearisation about g = 0 of the dynamic NGF
/// (Kamrin & Henann, Soft Matter 11, 2015): -A^2 g'' + (mu_s - mu) g. That operator is mu_s
/// times the gradient model's threshold operator -nu psi'' + (1 - Y) psi with nu = A^2/mu_s and
/// Y = mu/mu_s (threshold.hpp), so the same Sturm count decides: lambda_min >= 0 -> "static".
/// On an incline (g = 0 at the base, dg/dz = 0 at the surface) the layer flows for
/// h > H_stop = pi A / (2 sqrt(tan(theta) - mu_s)).
///
/// Then gamma_dot = sign(tau) g mu and I = g mu / sqrt(P), and u as for the gradient model.
/// Velocity control: U grows with the stress scale, so ln U(ln tau) = ln U_target is a 1D root,
/// found by a bracketed secant (each evaluation one direct solve).
#include <vector>

#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/solve1d.hpp"

namespace nlrheo {

/// The discrete fluidity on a fixed stress field.
struct NgfFluidity {
  std::vector<double> g;
  int correction_passes = 0;  ///< compact6 only
  double residual = 0;        ///< max |row residual| of the final g, rows scaled by 1/h^2 (units of g'')
  bool ok = false;            ///< false on a zero pivot or a correction that did not settle
  std::string message;
};

/// Assembles and solves the fluidity equation of `ngf` on `field` with walls `bottom`, `top`.
NgfFluidity solve_ngf_fluidity(const NgfParams& ngf, const StressField1D& field, Scheme scheme,
                               const BoundaryCondition& bottom, const BoundaryCondition& top);

/// The whole 1D NGF solve of `scene` (rheology.model = "ngf"): threshold, fluidity, velocity,
/// and velocity control when scene.U_target is set. `field` is the scene's stress field (at
/// the scene's stress parameter).
Solution1D solve_ngf_scene(const Scene& scene, const StressField1D& field);

}  // namespace nlrheo
