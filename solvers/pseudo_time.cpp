#include "nlrheo/solvers/pseudo_time.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <vector>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunmatrix/sunmatrix_band.h>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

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

/// RAII owner of the SUNDIALS objects of one march.
struct Cvode {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  void* mem = nullptr;
  ~Cvode() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

void check(int flag, const char* call) {
  if (flag < 0) throw ExternalError(fmt::format("SUNDIALS {} failed with flag {}", call, flag));
}

}  // namespace

PseudoTimeResult pseudo_time_march(const Discretization1D& disc, std::span<double> s, const PseudoTimeOptions& opt) {
  const std::size_t n = disc.size();
  Context c{disc, Tridiagonal(n), nullptr};
  Cvode cv;
  check(SUNContext_Create(nullptr, &cv.ctx), "SUNContext_Create");
  cv.y = N_VNew_Serial(to_sun(n), cv.ctx);
  std::copy(s.begin(), s.end(), N_VGetArrayPointer(cv.y));
  cv.mem = CVodeCreate(CV_BDF, cv.ctx);
  if (!cv.mem) throw ExternalError("CVodeCreate failed");
  check(CVodeInit(cv.mem, rhs, 0.0, cv.y), "CVodeInit");
  // s = ln I is O(1..100): absolute accuracy is what matters for a pre-conditioner of Newton.
  check(CVodeSStolerances(cv.mem, 1e-6, 1e-8), "CVodeSStolerances");
  check(CVodeSetUserData(cv.mem, &c), "CVodeSetUserData");
  cv.A = SUNBandMatrix(to_sun(n), 1, 1, cv.ctx);
  cv.LS = SUNLinSol_Band(cv.y, cv.A, cv.ctx);
  check(CVodeSetLinearSolver(cv.mem, cv.LS, cv.A), "CVodeSetLinearSolver");
  check(CVodeSetJacFn(cv.mem, jac), "CVodeSetJacFn");
  check(CVodeSetMaxNumSteps(cv.mem, opt.max_steps), "CVodeSetMaxNumSteps");
  check(CVodeSetMaxErrTestFails(cv.mem, 20), "CVodeSetMaxErrTestFails");
  check(CVodeSetMaxConvFails(cv.mem, 50), "CVodeSetMaxConvFails");
  // A poor guess can have jumps of tens in s between neighbours (I off by e^60): the first
  // steps must resolve the diffusion time of one cell, h^2/nu, and much less near such a jump.
  check(CVodeSetInitStep(cv.mem, 1e-6 / disc.rate()), "CVodeSetInitStep");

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
    const int flag = CVode(cv.mem, tout, cv.y, &t, CV_NORMAL);
    long nst = 0;
    CVodeGetNumSteps(cv.mem, &nst);
    res.steps = nst;
    res.t = t;
    res.rate_norm = rate_norm(N_VGetArrayPointer(cv.y));
    if (opt.verbose) std::fprintf(stderr, "  pseudo-time t = %.3e  steps = %ld  max|ds/dt| = %.3e\n", t, nst, res.rate_norm);
    if (flag < 0) {
      res.message = fmt::format("CVODE stopped at t = {:.3e} with flag {} ({})", t, flag, CVodeGetReturnFlagName(flag));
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
  const double* y = N_VGetArrayPointer(cv.y);
  bool finite = true;
  for (std::size_t i = 0; i < n; ++i) finite = finite && std::isfinite(y[i]);
  if (finite) std::copy(y, y + n, s.begin());
  return res;
}

}  // namespace nlrheo
