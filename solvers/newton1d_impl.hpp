#pragma once
// Newton1D's state, shared by its two files: newton1d.cpp (the choice of path, the SNES host)
// and newton1d_serial.cpp (the serial newtonls + bt). Private to the solvers layer.
#include <cstdlib>
#include <memory>
#include <span>
#include <vector>

#include "convergence.hpp"
#include "nlrheo/core/trace.hpp"
#include "nlrheo/solvers/newton1d.hpp"
#include "nlrheo/solvers/tridiagonal.hpp"
#include "petsc_module.hpp"

namespace nlrheo {

// The PETSc path is in the PETSc module (newton1d_snes.cpp), created on first use; it calls
// back into this Impl for the residual, the Jacobian, the Thomas solve and the convergence rule.
struct Newton1D::Impl final : petsc_module::Newton1DHost {
  const Discretization1D* disc;
  NewtonOptions options;
  bool use_serial = false;  // the serial path (see choose_backend)
  bool one_rank = true;
  std::unique_ptr<petsc_module::Newton1DSnes> snes;  // the PETSc path (created on first use)
  Tridiagonal tri;
  std::vector<double> thomas_c;  // Thomas scratch
  // serial path: iterate, residual, step, trial point, its residual
  std::vector<double> sx, sR, sy, sw, sG;
  int evaluations = 0;
  double last_inf = 0;
  Newton1D::SolveControl control;  // of the current solve

  Impl(const Discretization1D& d, NewtonOptions o)
      : disc(&d), options(o), tri(d.size()), thomas_c(d.size()) {}

  // The one place that picks the path. The serial path needs the whole grid on this rank; the
  // PETSc path is kept whenever the user talks to PETSc (PETSC_OPTIONS), so that its options
  // (monitors, -snes_test_jacobian, another -pc_type, -log_view) act as documented.
  static bool choose_backend(NewtonBackend b, bool one_rank) {
    if (!one_rank || b == NewtonBackend::Petsc) return false;
    if (b == NewtonBackend::Serial) return true;
    const char* env = std::getenv("PETSC_OPTIONS");
    return env == nullptr || *env == '\0';
  }

  // The convergence rule, shared by both paths (classify_convergence decides), and the trace.
  ConvergedReason verdict(int it, double inf, double fnorm, double step_norm, double s_inf) {
    last_inf = inf;
    if (options.verbose)
      trace("  newton {:3d}  |R|_inf = {:.3e}  |R|_2 = {:.3e}  |step|_2 = {:.3e}", it, inf, fnorm, step_norm);
    const ConvergedReason reason =
        classify_convergence({it, inf, fnorm, step_norm, s_inf, static_cast<double>(disc->size()),
                              options.tolerance, disc->residual_scale(), options.max_iterations});
    const double early = control.early_stop_step;
    if (reason == ConvergedReason::Iterating && it > 0 && early > 0 && step_norm <= early &&
        inf <= early * early * disc->residual_scale())
      return ConvergedReason::FnormAbs;
    return reason;
  }

  // newton1d_serial.cpp
  NewtonResult solve_serial(std::span<double> s);
  // The rest of a serial iteration that SNES's newtonls does after a failed line search.
  ConvergedReason line_search_failure(double fnorm) const;

  void create_snes() { snes = petsc_module::table().make_newton1d_snes(*this, one_rank); }

  // Newton1DHost: what the SNES path calls.
  std::size_t size() const override { return disc->size(); }
  int max_iterations() const override { return options.max_iterations; }
  void residual(const double* s, double* R, std::size_t first, std::size_t last) override {
    disc->residual(s, R, first, last);
    ++evaluations;
  }
  void jacobian(const double* s, std::size_t first, std::size_t last) override {
    disc->jacobian(s, tri, first, last);
  }
  const Tridiagonal& tridiagonal() const override { return tri; }
  bool solve_tridiagonal(const double* b, double* x) override {
    return nlrheo::solve_tridiagonal(tri, b, x, thomas_c.data());
  }
  int classify(int it, double inf, double fnorm, double step_norm, double s_inf) override {
    return static_cast<int>(verdict(it, inf, fnorm, step_norm, s_inf));
  }
  int residual_evaluations() const override { return evaluations; }
  double last_inf_norm() const override { return last_inf; }

  NewtonResult solve_snes(std::span<double> s) {
    evaluations = 0;
    return snes->solve(s);
  }
};

}  // namespace nlrheo
