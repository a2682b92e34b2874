#pragma once
// `--jobs N` of `nlrheo sweep` and `nlrheo threshold`: independent tasks (one row of a two-key
// sweep, one value of a coupled-flow sweep, one threshold of a curve) in up to N processes.
//
// Processes, not threads: the solvers' PETSc objects are not thread-safe. Each task runs in a
// child forked from this process (which must not have initialised PETSc: the children start it
// like any nlrheo process, docs/sweeps.md#parallel), writes its text to a file of a private
// folder and exits; the texts come back in task order, whatever order the children finish in, so
// the result is the same as with one job (tests/cli/test_sweep_cli.cpp).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace nlrheo::cli {

/// task(k) for k in [0, n); jobs <= 1 runs them in this process. progress(done, n) after each.
/// A task that throws (or a child that dies) stops the rest: InputError/SolverError with the
/// task's message, naming `describe(k)`.
std::vector<std::string> run_tasks(std::size_t n, int jobs,
                                   const std::function<std::string(std::size_t)>& task,
                                   const std::function<std::string(std::size_t)>& describe,
                                   const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The largest useful --jobs: InputError naming the rule when jobs < 1 or when started by mpirun
/// with jobs > 1 (forking an MPI rank is unsafe).
void check_jobs(int jobs);

}  // namespace nlrheo::cli
