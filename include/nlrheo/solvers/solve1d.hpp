#pragma once
/// The 1D solve of a scene, start to end: the one place that decides how a scene is solved.
///
///   nu = 0                  local rheology, I = I_loc(Y(z)), algebraic (no PDE)
///   neumann at both walls   lowest eigenvalue of the linearisation about I = 0 decides:
///                           lambda_min >= 0 -> "static" (a result, not a failure)
///   otherwise               Newton (PETSc SNES) from a WKB-like initial guess; if it fails,
///                           pseudo-time (SUNDIALS CVODE) brings the guess into the basin and
///                           Newton finishes. `solver.pseudo_time = "always"` forces the march.
///
/// Then I = e^s, gamma_dot = I sqrt(P/rho)/d, and u = integral of gamma_dot (fourth-order
/// quadrature), with the walls moving at -U_w and +U_w.
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "nlrheo/scene/scene.hpp"
#include "nlrheo/solvers/discretization1d.hpp"
#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/pseudo_time.hpp"

namespace nlrheo {

enum class FlowStatus { Flowing, Static, Failed };
const char* to_string(FlowStatus s);

struct Solution1D {
  StressField1D field;
  std::vector<double> s;  ///< ln I (empty when static)
  std::vector<double> I, gamma_dot, u;
  double wall_velocity = 0;  ///< U_w: walls at -U_w (bottom) and +U_w (top)
  FlowStatus status = FlowStatus::Failed;
  std::string method;        ///< "local", "eigenvalue", "newton", "pseudo_time+newton"
  std::string message;       ///< one line for humans; diagnostics on failure
  NewtonResult newton;       ///< the last Newton solve
  PseudoTimeResult pseudo_time;
  bool used_pseudo_time = false;
  double lambda_min = std::numeric_limits<double>::quiet_NaN();  ///< when both walls are neumann
};

class Solver1D {
 public:
  explicit Solver1D(Scene scene);
  ~Solver1D();
  Solver1D(Solver1D&&) noexcept;

  /// Cold start from the built-in initial guess.
  Solution1D solve();
  /// Warm start from a previous ln I (same grid), e.g. the last point of a sweep.
  Solution1D solve(std::span<const double> s_guess);

  const Scene& scene() const { return scene_; }
  const StressField1D& field() const { return field_; }
  const Discretization1D& discretization() const { return *disc_; }
  /// The initial guess: ln I_loc where Y > 1 (and the wall values), continued into the
  /// creeping regions with the local decay rate sqrt((1 - Y)/nu) of the linearised law.
  std::vector<double> initial_guess() const;

 private:
  Solution1D finish(Solution1D sol) const;
  Scene scene_;
  StressField1D field_;
  std::unique_ptr<Discretization1D> disc_;
  std::unique_ptr<Newton1D> newton_;
};

/// Convenience: Solver1D(scene).solve().
Solution1D solve_scene(const Scene& scene);

/// u(z) = integral of gamma_dot, fourth order on a uniform grid, shifted so that the walls move
/// with opposite velocities. Returns U_w.
double integrate_velocity(std::span<const double> gamma_dot, double h, std::span<double> u);

}  // namespace nlrheo
