#pragma once
/// The one error hierarchy of nlrheo.
///
///   Error            anything the library reports
///   ├ InputError     a scene, a file or an option is wrong: the CLI exits 2
///   ├ NumericalError a computation did not converge or produced a non-finite value: exit 3
///   │ └ SolverError  the same, raised by the PETSc/SUNDIALS layer (carries diagnostics)
///   └ ExternalError  a library or the system failed (I/O, PETSc error code): exit 3
///
/// Messages are one line, and for InputError they name the key, the value and the rule,
/// e.g. `rheology.alpha = -1: must be > 0`.
#include <stdexcept>
#include <string>

namespace nlrheo {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class InputError : public Error {
 public:
  using Error::Error;
};

class NumericalError : public Error {
 public:
  using Error::Error;
};

class SolverError : public NumericalError {
 public:
  using NumericalError::NumericalError;
};

class ExternalError : public Error {
 public:
  using Error::Error;
};

/// Exit codes of the command-line program.
enum ExitCode : int { kExitOk = 0, kExitInput = 2, kExitNumerical = 3 };

}  // namespace nlrheo
