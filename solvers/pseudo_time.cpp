#include "nlrheo/solvers/pseudo_time.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <vector>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunmatrix/sunmatrix_band.h>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"
#include "nlrheo/core/trace.hpp"
#include "sundials_support.hpp"

namespace nlrheo {

namespace {

// SUNDIALS' sunindextype is 64-bit on Debian 12; sizes are converted with a check.
sunindextype to_sun(std::size_t n) {
  const auto v = static_cast<sunindextype>(n);
  if (v < 0 || static_cast<std::size_t>(v) != n) throw InputError("grid too large for SUNDIALS indices");
  return v;
}

struct Context {
  const Discretization1D& disc;
  Tridiagonal tri;
  std::exception_ptr error;
};

int rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
  auto* c = static_cast<Context*>(user);
  const double* s = N_VGetArrayPointer(y);
  double* f = N_VGetArrayPointer(ydot);
  const std::size_t n = c->disc.size();
  c->disc.residual(s, f, 0, n);
  const double k = c->disc.rate();
  for (std::size_t i = 0; i < n; ++i) {
    f[i] *= k;
    if (!std::isfinite(f[i])) return 1;  // recoverable: CVODE cuts the step
  }
  return 0;
}

int jac(realtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
  auto* c = static_cast<Context*>(user);
  const double* s = N_VGetArrayPointer(y);
  const std::size_t n = c->disc.size();
  c->disc.jacobian(s, c->tri, 0, n);
  const double k = c->disc.rate();
  SUNMatZero(J);
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = static_cast<sunindextype>(i);
    SM_ELEMENT_B(J, r, r) = k * c->tri.diag[i];
    if (i > 0) SM_ELEMENT_B(J, r, r - 1) = k * c->tri.lower[i];
    if (i + 1 < n) SM_ELEMENT_B(J, r, r + 1) = k * c->tri.upper[i];
  }
  return 0;
}

using sundials::check;

}  // namespace

PseudoTimeResult pseudo_time_march(const Discretization1D& disc, std::span<double> s,
                                   const PseudoTimeOptions& opt) {
  const std::size_t n = disc.size();
  Context c{disc, Tridiagonal(n), nullptr};
  // Declared in creation order: freed in reverse, the context last.
  sundials::Context ctx(sundials::make_context(nullptr));
  sundials::Vector y(N_VNew_Serial(to_sun(n), ctx));
  if (!y) throw ExternalError("N_VNew_Serial failed");
  std::copy(s.begin(), s.end(), N_VGetArrayPointer(y));
  sundials::Matrix A;
  sundials::LinearSolver LS;
  sundials::CvodeMemory mem(sundials::make_cvode_bdf(ctx));
  check(CVodeInit(mem, rhs, 0.0, y), "CVodeInit");
  // s = ln I is O(1..100): absolute accuracy is what matters for a pre-conditioner of Newton.
  check(CVodeSStolerances(mem, 1e-6, 1e-8), "CVodeSStolerances");
  check(CVodeSetUserData(mem, &c), "CVodeSetUserData");
  A.reset(SUNBandMatrix(to_sun(n), 1, 1, ctx));
  LS.reset(SUNLinSol_Band(y, A, ctx));
  check(CVodeSetLinearSolver(mem, LS, A), "CVodeSetLinearSolver");
  check(CVodeSetJacFn(mem, jac), "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(mem, opt.max_steps), "CVodeSetMaxNumSteps");
  check(CVodeSetMaxErrTestFails(mem, 20), "CVodeSetMaxErrTestFails");
  check(CVodeSetMaxConvFails(mem, 50), "CVodeSetMaxConvFails");
  // A poor guess can have jumps of tens in s between neighbours (I off by e^60): the first
  // steps must resolve the diffusion time of one cell, h^2/nu, and much less near such a jump.
  check(CVodeSetInitStep(mem, 1e-6 / disc.rate()), "CVodeSetInitStep");

  PseudoTimeResult res;
  std::vector<double> f(n);
  auto rate_norm = [&](const double* y) {
    disc.residual(y, f.data(), 0, n);
    double m = 0;
    for (double v : f) m = std::max(m, std::fabs(v));
    return m * disc.rate();
  };

  // March in geometrically growing chunks and look at the flow rate after each: the time
  // scales range from h^2/nu (diffusion across a cell) to l^2/nu and beyond.
  double t = 0, tout = 1e-2;
  while (true) {
    const int flag = CVode(mem, tout, y, &t, CV_NORMAL);
    long nst = 0;
    CVodeGetNumSteps(mem, &nst);
    res.steps = nst;
    res.t = t;
    res.rate_norm = rate_norm(N_VGetArrayPointer(y));
    if (opt.verbose)
      trace("  pseudo-time t = {:.3e}  steps = {}  max|ds/dt| = {:.3e}", t, nst, res.rate_norm);
    if (flag < 0) {
      res.message = fmt::format("CVODE stopped at t = {:.3e} with flag {} ({})", t, flag,
                                sundials::cvode_flag_name(flag));
      break;
    }
    if (res.rate_norm <= opt.switch_tolerance) {
      res.reached = true;
      res.message = fmt::format("steady to {:.1e} at t = {:.3e} after {} steps", res.rate_norm, t, nst);
      break;
    }
    if (tout >= opt.t_max) {
      res.message = fmt::format("not steady at t_max = {:.3e} (max|ds/dt| = {:.3e})", t, res.rate_norm);
      break;
    }
    tout = std::min(tout * 4, opt.t_max);
  }
  const double* yv = N_VGetArrayPointer(y);
  bool finite = true;
  for (std::size_t i = 0; i < n; ++i) finite = finite && std::isfinite(yv[i]);
  if (finite) std::copy(yv, yv + n, s.begin());
  return res;
}

}  // namespace nlrheo
