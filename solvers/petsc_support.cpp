#include "petsc_support.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>
#include <limits>

#include "petsc_handles.hpp"

namespace nlrheo::petsc {

namespace {
std::filesystem::path& session_base() {
  static std::filesystem::path base;
  return base;
}

void finalize_at_exit() {
  PetscBool finalized = PETSC_FALSE;
  PetscFinalized(&finalized);
  if (!finalized) PetscFinalize();
  if (!session_base().empty()) {
    std::error_code ec;
    std::filesystem::remove_all(session_base(), ec);
  }
}
}  // namespace

bool initialized() {
  PetscBool done = PETSC_FALSE;
  PetscInitialized(&done);
  return done == PETSC_TRUE;
}

double ensure_initialized() {
  PetscBool initialized = PETSC_FALSE;
  PetscInitialized(&initialized);
  if (initialized) return 0;
  const auto t0 = std::chrono::steady_clock::now();
  if (std::getenv("OMPI_COMM_WORLD_SIZE") == nullptr) {
    // Not started by mpirun: a single process. OpenMPI's singleton start-up would otherwise
    // spawn a run-time daemon and probe the network (measured: 0.9 s of a 1.1 s solve);
    // isolated with shared-memory-free self transport it takes 0.2 s. The user's settings win.
    setenv("OMPI_MCA_ess_singleton_isolated", "1", 0);
    setenv("OMPI_MCA_btl", "self", 0);
    setenv("OMPI_MCA_pml", "ob1", 0);
    // Singletons started at the same moment (ctest -j, sweeps in parallel) share OpenMPI's
    // session directory tree in /tmp and race on creating and removing it (seen in CI:
    // "mkdir ... /tmp/ompi.vm.0/jf.0/1: No such file or directory", orte_init failed). Each
    // process gets its own base, removed at exit.
    if (std::getenv("OMPI_MCA_orte_tmpdir_base") == nullptr) {
      std::error_code ec;
      const auto base =
          std::filesystem::temp_directory_path(ec) / ("nlrheo-ompi-" + std::to_string(::getpid()));
      if (!ec && std::filesystem::create_directories(base, ec) && !ec) {
        setenv("OMPI_MCA_orte_tmpdir_base", base.c_str(), 1);
        session_base() = base;
      }
    }
  }
  // No command-line arguments: nlrheo owns argv; PETSc options come from PETSC_OPTIONS.
  const PetscErrorCode ierr = PetscInitializeNoArguments();
  if (ierr != 0)
    throw ExternalError(fmt::format("PetscInitialize failed (error {})", static_cast<int>(ierr)));
  // PETSc's own signal handler would turn a SIGINT into an abort with a traceback; the
  // program handles interruption itself.
  PetscPopSignalHandler();
  std::atexit(finalize_at_exit);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The rule's verdicts are handed to SNES as they are: the numbers must be PETSc's.
static_assert(static_cast<int>(ConvergedReason::Iterating) == SNES_CONVERGED_ITERATING);
static_assert(static_cast<int>(ConvergedReason::FnormAbs) == SNES_CONVERGED_FNORM_ABS);
static_assert(static_cast<int>(ConvergedReason::SnormRelative) == SNES_CONVERGED_SNORM_RELATIVE);
static_assert(static_cast<int>(ConvergedReason::FnormNan) == SNES_DIVERGED_FNORM_NAN);
static_assert(static_cast<int>(ConvergedReason::MaxIterations) == SNES_DIVERGED_MAX_IT);
// and so must the names the serial 1D path gives for SNES's own verdicts (reason_name)
static_assert(static_cast<int>(ConvergedReason::FunctionDomain) == SNES_DIVERGED_FUNCTION_DOMAIN);
static_assert(static_cast<int>(ConvergedReason::FunctionCount) == SNES_DIVERGED_FUNCTION_COUNT);
static_assert(static_cast<int>(ConvergedReason::LinearSolve) == SNES_DIVERGED_LINEAR_SOLVE);
static_assert(static_cast<int>(ConvergedReason::LineSearch) == SNES_DIVERGED_LINE_SEARCH);
static_assert(static_cast<int>(ConvergedReason::LocalMin) == SNES_DIVERGED_LOCAL_MIN);

PetscErrorCode max_norms(SNES snes, PetscReal* residual_inf, PetscReal* s_inf) {
  Vec F, x;
  PetscCall(SNESGetFunction(snes, &F, nullptr, nullptr));
  PetscCall(VecNorm(F, NORM_INFINITY, residual_inf));
  PetscCall(SNESGetSolution(snes, &x));
  PetscCall(VecNorm(x, NORM_INFINITY, s_inf));
  return PETSC_SUCCESS;
}

void gather_natural(DM da, Vec x, std::vector<double>& full) {
  NaturalGather once;  // handles: the scatter and both vectors are freed on a throw too
  gather_natural(da, x, full, once);
}

void gather_natural(DM da, Vec x, std::vector<double>& full, NaturalGather& kept) {
  if (!kept.scatter) {
    NLRHEO_PETSC(DMDACreateNaturalVector(da, kept.natural.out()));
    NLRHEO_PETSC(VecScatterCreateToAll(kept.natural, kept.scatter.out(), kept.all.out()));
  }
  NLRHEO_PETSC(DMDAGlobalToNaturalBegin(da, x, INSERT_VALUES, kept.natural));
  NLRHEO_PETSC(DMDAGlobalToNaturalEnd(da, x, INSERT_VALUES, kept.natural));
  NLRHEO_PETSC(VecScatterBegin(kept.scatter, kept.natural, kept.all, INSERT_VALUES, SCATTER_FORWARD));
  NLRHEO_PETSC(VecScatterEnd(kept.scatter, kept.natural, kept.all, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar* a;
  NLRHEO_PETSC(VecGetArrayRead(kept.all, &a));
  std::copy(a, a + full.size(), full.begin());
  NLRHEO_PETSC(VecRestoreArrayRead(kept.all, &a));
}

void throw_error(PetscErrorCode code, const char* call, const char* file, int line) {
  const char* text = nullptr;
  char* specific = nullptr;  // the message of the error PETSc raised last (e.g. MUMPS's INFOG(1))
  PetscErrorMessage(code, &text, &specific);
  throw ExternalError(fmt::format("PETSc error {} ({}{}{}) in {} at {}:{}", static_cast<int>(code),
                                  text ? text : "?", specific && *specific ? ": " : "",
                                  specific ? specific : "", call, file, line));
}

void create_dmda_newton(MPI_Comm comm, DM da, const DmdaNewtonCallbacks& cb, PetscInt max_iterations,
                        PetscInt max_residuals, SNES* snes, Mat* J) {
  NLRHEO_PETSC(SNESCreate(comm, snes));
  NLRHEO_PETSC(SNESSetDM(*snes, da));
  NLRHEO_PETSC(SNESSetType(*snes, SNESNEWTONLS));
  NLRHEO_PETSC(DMDASNESSetFunctionLocal(da, INSERT_VALUES, cb.residual, cb.context));
  NLRHEO_PETSC(DMCreateMatrix(da, J));
  NLRHEO_PETSC(SNESSetJacobian(*snes, *J, *J, nullptr, nullptr));
  NLRHEO_PETSC(DMDASNESSetJacobianLocal(da, cb.jacobian, cb.context));
  NLRHEO_PETSC(SNESSetConvergenceTest(*snes, cb.converged, cb.context, nullptr));
  NLRHEO_PETSC(SNESSetTolerances(*snes, 0, 0, 0, max_iterations, max_residuals));
  SNESLineSearch ls;
  NLRHEO_PETSC(SNESGetLineSearch(*snes, &ls));
  NLRHEO_PETSC(SNESLineSearchSetType(ls, SNESLINESEARCHBT));
}

SnesOutcome solve_snes(SNES snes, Vec x, const std::exception_ptr& callback_error) {
  const PetscErrorCode ierr = SNESSolve(snes, nullptr, x);
  if (callback_error) std::rethrow_exception(callback_error);
  NLRHEO_PETSC(ierr);
  SnesOutcome o{};
  NLRHEO_PETSC(SNESGetConvergedReason(snes, &o.reason));
  NLRHEO_PETSC(SNESGetIterationNumber(snes, &o.iterations));
  return o;
}

}  // namespace nlrheo::petsc
