#pragma once
/// The discrete 2D non-local law in the log variable s = ln I (second order, 5-point).
///
/// Continuous form (docs/physics.md#non-local-law): nu d^2 Laplacian(I) = I g(x, z, I),  g = 1 - mu_a/mu(I).
/// Divided by I only differences of s appear. With a_E = s_{i+1,j} - s_{i,j} (and W, N, S
/// alike), w_x = k/h_x^2, w_z = k/h_z^2, k = 1/(1/h_x^2 + 1/h_z^2) and c = k/nu, row (i, j) is
///
///   R = w_x (expm1(a_E) + expm1(a_W)) + w_z (expm1(a_N) + expm1(a_S)) - c g_{ij}
///
/// (w_x + w_z = 1: R is dimensionless with O(1) terms, so max|R| ~ 1e-15 is the round-off
/// floor; rate() = nu/k turns R into the physical residual nu Laplacian(I)/I - g.) A field
/// that does not depend on x gives R_2D = w_z R_1D of discretization1d.hpp's second-order
/// scheme: the same discrete solution.
///
/// Boundary nodes: fixed (dirichlet/local) R = s_D - s; neumann: mirror ghost (s_{-1} = s_1,
/// second order); periodic: the DMDA's periodic ghosts. The Jacobian's diagonal is negative,
/// so ds/dt = rate() R is the stable pseudo-time flow (see pseudo_time.hpp).
#include <memory>
#include <vector>

#include "nlrheo/rheology/friction_law.hpp"
#include "nlrheo/scene/scene2d.hpp"

namespace nlrheo {

/// A rank's patch of the grid: owned nodes [xs, xs+xm) x [zs, zs+zm), and the ghosted array
/// `s` (what DMDAVecGetArray gives) covering [gxs, gxs+gxm) x [gzs, gzs+gzm) in row-major
/// order, x fastest. Periodic directions have ghost indices -1 and n.
struct Patch2D {
  int xs = 0, xm = 0, zs = 0, zm = 0;
  int gxs = 0, gxm = 0, gzs = 0, gzm = 0;
  std::size_t ghosted(int i, int j) const {
    return static_cast<std::size_t>(j - gzs) * static_cast<std::size_t>(gxm) +
           static_cast<std::size_t>(i - gxs);
  }
  std::size_t owned(int i, int j) const {
    return static_cast<std::size_t>(j - zs) * static_cast<std::size_t>(xm) + static_cast<std::size_t>(i - xs);
  }
};

/// One Jacobian row: up to 5 columns (node indices as the patch sees them, periodic ghosts
/// included) and their values.
struct JacobianRow {
  int i = 0, j = 0, count = 0;
  int col_i[5]{}, col_j[5]{};
  double value[5]{};
};
struct JacobianSink {
  virtual ~JacobianSink() = default;
  virtual void row(const JacobianRow& r) = 0;
};

class Discretization2D {
 public:
  virtual ~Discretization2D() = default;
  /// R on the owned nodes of `p` into R (indexed p.owned).
  virtual void residual(const double* s, const Patch2D& p, double* R) const = 0;
  /// dR/ds row by row over the owned nodes.
  virtual void jacobian(const double* s, const Patch2D& p, JacobianSink& sink) const = 0;

  /// The same law and nu on another field (kept by reference): a multigrid level's operator.
  virtual std::unique_ptr<Discretization2D> on_field(const StressField2D& field) const = 0;

  const StressField2D& field() const { return *field_; }
  double rate() const { return rate_; }

 protected:
  const StressField2D* field_ = nullptr;
  double rate_ = 0;
};

/// The discretisation on `field` (kept by reference: it must outlive the result). The friction
/// law is chosen here, once (a template per law).
std::unique_ptr<Discretization2D> make_discretization2d(const Rheology& rheology, const StressField2D& field);

/// Serial helper (tests, pseudo-time on one rank): the ghosted array of a full-grid s (index
/// j * n_x + i), periodic ghosts filled by wrap-around, and its patch.
std::vector<double> ghosted_serial(const StressField2D& f, const double* s, Patch2D& patch);

}  // namespace nlrheo
