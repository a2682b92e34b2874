#pragma once
// PETSc glue kept in one place: initialisation, the error-checking macro, version shims.
// Private to the solvers layer: no PETSc type appears in a public header.
#include <petscsys.h>

#include <string>

#include <fmt/format.h>

#include "nlrheo/core/error.hpp"

// PETSc 3.18 (Debian 12) has no PETSC_SUCCESS yet.
#ifndef PETSC_SUCCESS
#define PETSC_SUCCESS 0
#endif

namespace nlrheo::petsc {

/// Initialises PETSc once per process (options from the PETSC_OPTIONS environment variable,
/// e.g. PETSC_OPTIONS=-log_view) and finalises it at exit. Returns the seconds it took the
/// first time (0 afterwards), so benchmarks can report it separately.
double ensure_initialized();

[[noreturn]] void throw_error(PetscErrorCode code, const char* call, const char* file, int line);

}  // namespace nlrheo::petsc

/// Every PETSc call made from C++ goes through this: an error becomes nlrheo::ExternalError.
#define NLRHEO_PETSC(call)                                                     \
  do {                                                                         \
    const PetscErrorCode nlrheo_petsc_ierr_ = (call);                          \
    if (nlrheo_petsc_ierr_ != 0)                                               \
      ::nlrheo::petsc::throw_error(nlrheo_petsc_ierr_, #call, __FILE__, __LINE__); \
  } while (0)
