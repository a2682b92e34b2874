#pragma once
/// The discrete 1D non-local law in the log variable s = ln I.
///
/// Continuous form (docs/physics.md#non-local-law):  nu d^2 I'' = I g(z, I),   g = 1 - mu_a(z)/mu(I).
/// Dividing by I_i makes only differences of s appear, so a creeping zone where I spans
/// hundreds of decades stays well scaled. With a = s_{i+1} - s_i, b = s_{i-1} - s_i,
/// c = h^2/nu and g_j = g(z_j, s_j), the residual of row i is
///
///   second_order:  R_i = expm1(a) + expm1(b) - c g_i
///   compact4:      R_i = expm1(a) + expm1(b) - (c/12) (e^a g_{i+1} + 10 g_i + e^b g_{i-1})
///
/// (compact4 is Numerov's scheme for I'' = F(z, I), fourth order, still tridiagonal).
///
///   compact6:      R_i = compact4's R_i + tau_i,   tau_i = (c/240) sum_k w_k e^{s_k - s_i} g_k
///
/// Numerov's truncation error is  delta^2 I - (h^2/12)(F_{i+1} + 10 F_i + F_{i-1}) = -(h^6/240) I^(6)
/// + O(h^8), and h^6 I^(6) = h^6 F'''' = h^2 delta^4 F + O(h^8): w is the fourth difference
/// (1, -4, 6, -4, 1) centred on i, so the rows are the classical sixth-order five-point scheme
/// (-F_{i-2} + 24 F_{i-1} + 194 F_i + 24 F_{i+1} - F_{i+2}) h^2/240. Next to a Dirichlet (local,
/// no-flow) wall the fourth difference is the six-point one-sided one, second order in F'''', so
/// the row's error stays O(h^8): (2, -9, 16, -14, 6, -1) on nodes 0..5 for row 1 (mirrored at
/// the top). A Neumann wall mirrors the nodes (s_{-k} = s_k), as the compact4 row there does.
/// tau is a deferred correction: it is computed from a solution (`defect_correction`) and then
/// held fixed (`set_correction`) while Newton solves R = 0 with compact4's exact tridiagonal
/// Jacobian; Solver1D repeats this until tau no longer moves the solution (see solve1d.hpp).
/// expm1 keeps the tiny curvature of nearly uniform profiles free of cancellation.
/// R is dimensionless and O(h^2) at a solution's neighbourhood; round-off is ~1e-16.
///
/// Boundary rows: dirichlet/local  R_0 = s_D - s_0;  neumann  mirror ghost s_{-1} = s_1
/// (dI/dz = 0 to second order; the ghost's g is mirrored too). A no-flow wall (I = 0, s = -inf)
/// keeps a dummy row R_0 = -s_0 and its neighbour sees e^{s_0 - s_1} = 0: I/I_1 there is 0.
///
/// Polar (annulus, r = radius): the conservative Laplacian (1/r)(r I')' gives
///   R_i = w+ expm1(a) + w- expm1(b) - c g_i,  w+- = r_{i+-1/2}/r_i  (second order only).
///
/// The sign convention makes the Jacobian's diagonal negative, so ds/dt = (nu/h^2) R is the
/// stable pseudo-time flow of the same law (see pseudo_time.hpp).
#include <algorithm>
#include <memory>
#include <span>
#include <vector>

#include "nlrheo/rheology/friction_law.hpp"
#include "nlrheo/scene/scene.hpp"

namespace nlrheo {

/// Tridiagonal matrix in three arrays: row i is lower[i] * x[i-1] + diag[i] * x[i] + upper[i] * x[i+1].
struct Tridiagonal {
  std::vector<double> lower, diag, upper;
  explicit Tridiagonal(std::size_t n = 0) : lower(n), diag(n), upper(n) {}
  std::size_t size() const { return diag.size(); }
};

/// One end of the grid as the discretisation sees it.
struct DiscreteBoundary {
  bool neumann = false;
  bool no_flow = false;  ///< I = 0 at the wall
  double s_value = 0;    ///< ln I imposed (dirichlet and local)
  /// d s_value / d ln(stress scale): nonzero for "local" walls, whose I_loc moves with the stress.
  double ds_dlnstress = 0;
};

/// The discrete residual and its exact Jacobian. The friction law is chosen once, at
/// construction (a template instantiated per law); evaluation is a plain loop over spans.
class Discretization1D {
 public:
  virtual ~Discretization1D() = default;

  std::size_t size() const { return n_; }
  double h() const { return h_; }

  /// Rows [first, last) of R(s). `s` is indexed globally and must be readable at first-1 and
  /// last (when those exist): that is the ghost layer of a distributed vector.
  virtual void residual(const double* s, double* R, std::size_t first, std::size_t last) const = 0;
  /// Rows [first, last) of dR/ds into J (sized n; other rows untouched).
  virtual void jacobian(const double* s, Tridiagonal& J, std::size_t first, std::size_t last) const = 0;

  void residual(std::span<const double> s, std::span<double> R) const { residual(s.data(), R.data(), 0, n_); }
  void jacobian(std::span<const double> s, Tridiagonal& J) const { jacobian(s.data(), J, 0, n_); }

  /// dR/d ln(lambda) when the applied stress field is scaled as mu_a -> lambda mu_a (velocity
  /// control: the stress is an unknown fixed by the wall velocity). With a correction set
  /// (compact6), tau's own dependence on the stress at s is included.
  virtual void stress_derivative(const double* s, double* dR) const = 0;

  /// compact6: the correction tau(s) of every row (0 on Dirichlet rows); see the header comment.
  /// Other schemes: zeros. Needs the whole grid (n >= 7).
  virtual void defect_correction(const double* s, double* tau) const = 0;
  /// Holds tau fixed in the residual (every row i gets + tau[i]); an empty span removes it. The
  /// Jacobian is unchanged: it is exact for the residual at fixed tau.
  void set_correction(std::span<const double> tau) { tau_.assign(tau.begin(), tau.end()); }
  bool has_correction() const { return !tau_.empty(); }
  /// True for compact6 (the scheme that uses the correction).
  bool sixth_order() const { return sixth_; }

  bool no_flow_at_bottom() const { return no_flow_lo_; }
  bool no_flow_at_top() const { return no_flow_hi_; }

  /// The size of R's largest terms: the differences are O(1) and the source c g with |g| <= 1, so
  /// round-off in R is ~1e-16 max(1, h^2/nu). Convergence tolerances are relative to it.
  double residual_scale() const { return std::max(1.0, 1.0 / rate_); }

  /// nu/h^2: the factor between R and the physical residual nu I''/I - g.
  double rate() const { return rate_; }

 protected:
  std::size_t n_ = 0;
  double h_ = 0, rate_ = 0;
  bool no_flow_lo_ = false, no_flow_hi_ = false;
  bool sixth_ = false;
  std::vector<double> tau_;  ///< frozen correction added to R (empty: none)
};

/// Builds the discretisation of `scene` on the stress field `field` (which it copies what it needs from).
std::unique_ptr<Discretization1D> make_discretization(const Rheology& rheology, const StressField1D& field,
                                                      Scheme scheme, DiscreteBoundary bottom,
                                                      DiscreteBoundary top);

/// The boundary values a scene imposes (local: ln I_loc(Y) at the wall).
DiscreteBoundary discrete_boundary(const Rheology& r, const BoundaryCondition& bc, double Y_wall);

}  // namespace nlrheo
