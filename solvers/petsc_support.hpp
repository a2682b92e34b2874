#pragma once
// PETSc glue kept in one place: initialisation, the error-checking macro, version shims.
// Private to the solvers layer: no PETSc type appears in a public header.
#include <petscdmda.h>
#include <petscsnes.h>
#include <petscsys.h>

#include <exception>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "convergence.hpp"
#include "nlrheo/core/error.hpp"
#include "petsc_handles.hpp"

// PETSc 3.18 (Debian 12) has no PETSC_SUCCESS yet.
#ifndef PETSC_SUCCESS
#define PETSC_SUCCESS 0
#endif

namespace nlrheo::petsc {

/// Initialises PETSc once per process (options from the PETSC_OPTIONS environment variable,
/// e.g. PETSC_OPTIONS=-log_view) and finalises it at exit. Returns the seconds it took the
/// first time (0 afterwards), so benchmarks can report it separately.
double ensure_initialized();

/// True once PETSc is initialised in this process.
bool initialized();

[[noreturn]] void throw_error(PetscErrorCode code, const char* call, const char* file, int line);

/// The one convergence rule (convergence.hpp) as SNES's verdict.
inline SNESConvergedReason classify_convergence(const ConvergenceInput& in) {
  return static_cast<SNESConvergedReason>(nlrheo::classify_convergence(in));
}

/// The callbacks of a Newton solve on a DMDA (the 1D and 2D solvers' Impl statics).
struct DmdaNewtonCallbacks {
  PetscErrorCode (*residual)(DMDALocalInfo*, void*, void*, void*);
  PetscErrorCode (*jacobian)(DMDALocalInfo*, void*, Mat, Mat, void*);
  PetscErrorCode (*converged)(SNES, PetscInt, PetscReal, PetscReal, PetscReal, SNESConvergedReason*, void*);
  void* context;
};

/// The SNES both Newton solvers use on `da`: line-search Newton with a backtracking line search,
/// the local residual and Jacobian on the DM's matrix (created into `*J`), the one convergence
/// rule (petsc::classify_convergence through `converged`) and no tolerance of PETSc's own, at most
/// `max_iterations` iterations and `max_residuals` residual evaluations. Created into `*snes`.
void create_dmda_newton(MPI_Comm comm, DM da, const DmdaNewtonCallbacks& callbacks, PetscInt max_iterations,
                        PetscInt max_residuals, SNES* snes, Mat* J);

/// SNESSolve from `x`, shared by the 1D and 2D Newton solvers. An exception that a callback
/// caught and stored in `callback_error` is rethrown first (PETSc's own code then only says that
/// the callback failed), then a PETSc error; otherwise the converged reason and the iterations.
struct SnesOutcome {
  SNESConvergedReason reason;
  PetscInt iterations;
};
SnesOutcome solve_snes(SNES snes, Vec x, const std::exception_ptr& callback_error);

/// The whole of the DMDA vector `x` in natural order (index (j n_x + i) dof + component) on every
/// rank, into `full` (pre-sized). Collective.
void gather_natural(DM da, Vec x, std::vector<double>& full);

/// What gather_natural makes on `da`: the natural-order vector, its copy on every rank and the
/// scatter between them. Kept by a solver that gathers once per solve, many solves (a Newton2D
/// across a sweep's values: making them was ~2 % of a warm solve).
struct NaturalGather {
  Handle<Vec> natural, all;
  Handle<VecScatter> scatter;
};
/// gather_natural with the objects in `kept`, made on the first call (`da` must stay the same).
void gather_natural(DM da, Vec x, std::vector<double>& full, NaturalGather& kept);

/// The two norms the rule needs from a SNES in its convergence test: max |R| and max |s|.
PetscErrorCode max_norms(SNES snes, PetscReal* residual_inf, PetscReal* s_inf);

}  // namespace nlrheo::petsc

/// Every PETSc call made from C++ goes through this: an error becomes nlrheo::ExternalError.
#define NLRHEO_PETSC(call)                                                         \
  do {                                                                             \
    const PetscErrorCode nlrheo_petsc_ierr_ = (call);                              \
    if (nlrheo_petsc_ierr_ != 0)                                                   \
      ::nlrheo::petsc::throw_error(nlrheo_petsc_ierr_, #call, __FILE__, __LINE__); \
  } while (0)
