#pragma once
/// The 1D solve of a scene, start to end: the one place that decides how a scene is solved.
///
///   nu = 0                  local rheology, I = I_loc(Y(z)), algebraic (no PDE)
///   no wall imposes I > 0   (neumann or no-flow walls) the lowest eigenvalue of the
///                           linearisation about I = 0 decides: lambda_min >= 0 -> "static"
///                           (a result, not a failure)
///   otherwise               Newton (PETSc SNES) from a WKB-like initial guess; if it fails,
///                           pseudo-time (SUNDIALS CVODE) brings the guess into the basin and
///                           Newton finishes. `solver.pseudo_time = "always"` forces the march.
///
/// Velocity control (scene.U_target): Newton on ln(tau) for ln U(tau) = ln U_target, each step
/// a warm-started inner solve; dU/dln(tau) is exact, from one tridiagonal solve with the
/// converged Jacobian (implicit function theorem), so the outer iteration converges
/// quadratically too. Safeguarded by bisection once the root is bracketed.
///
/// compact6 (deferred correction, see discretization1d.hpp): a cold start first runs Newton on
/// compact4 alone until a step <= 0.1 with max|R| <= 0.01 (scaled), i.e. into Newton's quadratic
/// regime; a warm start runs Newton with tau taken at its guess. Then correction passes: tau
/// recomputed at s and one Newton step on R4 + tau with compact4's Jacobian, always taken, until
/// a step moves s by <= 1e-10 (2-norm; tau depends on s only through h^2/240 times a fourth
/// difference, so the passes converge like Newton steps: 2-3 passes on the shear cell; after 8
/// without settling, Newton with its line search takes over once). A last Newton solve with the
/// final tau confirms convergence with the usual rule (at iteration 0 on the shear cell) and
/// gives the reported residual. The passes count as Newton iterations.
///
/// rheology.model = "ngf": the nonlocal granular fluidity model instead, linear in g for the
/// given stress field: one direct solve (ngf1d.hpp), with the same Solution1D (and its g).
///
/// Then I = e^s, gamma_dot = sign(tau) I sqrt(P/rho)/d, and u = integral of gamma_dot
/// (fourth-order quadrature; sixth order for compact6) from the velocity origin of the geometry.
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
  std::vector<double> omega;  ///< angular velocity (annulus); u is then u_theta = omega r
  std::vector<double> g;      ///< NGF: the fluidity (gamma_dot = g mu); empty for the gradient model
  /// The moving wall's speed: U_w for opposite walls (at -U_w and +U_w), u(top) - u(bottom) with
  /// a fixed bottom, u_theta(R_i) for the annulus.
  double wall_velocity = 0;
  double tau = 0;            ///< the stress scale used (found, under velocity control)
  double Y_parameter = 0;    ///< the geometry's Y key at that stress
  int outer_iterations = 0;  ///< velocity control: Newton steps on ln(tau)
  /// compact6: the correction passes (each one Newton step with tau updated; 0 for the other
  /// schemes). `newton` sums the iterations of the Newton solves and the passes.
  int corrections = 0;
  FlowStatus status = FlowStatus::Failed;
  std::string method;   ///< "local", "eigenvalue", "newton", "pseudo_time+newton"
  std::string message;  ///< one line for humans; diagnostics on failure
  NewtonResult newton;  ///< the last Newton solve
  PseudoTimeResult pseudo_time;
  bool used_pseudo_time = false;
  double lambda_min = std::numeric_limits<double>::quiet_NaN();  ///< when no wall imposes I > 0
};

class Solver1D {
 public:
  explicit Solver1D(Scene scene);
  /// With a given stress field on the scene's grid (manufactured solutions, fields from elsewhere).
  Solver1D(Scene scene, StressField1D field);
  ~Solver1D();
  Solver1D(Solver1D&&) noexcept;

  /// Cold start from the built-in initial guess.
  Solution1D solve();
  /// Warm start from a previous ln I (same grid), e.g. the last point of a sweep.
  Solution1D solve(std::span<const double> s_guess);

  /// Continuation: the next scene of a sweep. Keeps the Newton solver when the grid size is
  /// unchanged, so a warm start costs only residual and Jacobian evaluations.
  void set_scene(Scene scene);

  const Scene& scene() const { return scene_; }
  const StressField1D& field() const { return field_; }
  const Discretization1D& discretization() const { return *disc_; }
  /// The initial guess: ln I_loc where Y > 1 (and the wall values), continued into the
  /// creeping regions with the local decay rate sqrt((1 - Y)/nu) of the linearised law.
  std::vector<double> initial_guess() const;

 private:
  Solution1D solve_at_fixed_stress(std::span<const double> s_guess);
  Solution1D solve_velocity_controlled(std::span<const double> s_guess);
  void rebuild();  // field-dependent parts: discretisation (and Newton's pointer to it)
  Solution1D finish(Solution1D sol) const;
  bool correct(Solution1D& sol);  // compact6's deferred-correction passes; false if a Newton solve failed
  Scene scene_;
  StressField1D field_;
  std::unique_ptr<Discretization1D> disc_;
  std::unique_ptr<Newton1D> newton_;
};

/// Convenience: Solver1D(scene).solve().
Solution1D solve_scene(const Scene& scene);

/// Cumulative integral C_i = integral from z_0 to z_i of f on a uniform grid. order 4: cubic
/// through four points per interval; order 6 (compact6's velocity): quintic through six points
/// per interval; fewer points than the rule needs: the fourth-order rule, then the trapezoid.
void cumulative_integral(std::span<const double> f, double h, std::span<double> C, int order = 4);
/// The weights W of the same rule for the whole interval: C_{n-1} = sum_i W_i f_i.
std::vector<double> quadrature_weights(std::size_t n, double h, int order = 4);
/// The velocity quadrature's order for a scheme: 6 for compact6, else 4.
int quadrature_order(Scheme scheme);

/// Velocity from the shear rate for the field's origin; returns the wall velocity (see Solution1D).
double integrate_velocity(const StressField1D& field, std::span<const double> gamma_dot, std::span<double> u,
                          std::vector<double>* omega, int order = 4);

}  // namespace nlrheo
