// The PETSc module's one exported symbol (petsc_module.hpp): its table of functions.
#include "petsc_entry.hpp"

#include <string_view>

#include "nlrheo/core/trace.hpp"
#include "petsc_support.hpp"

namespace nlrheo::petsc {

namespace {
// The module has its own copy of trace.cpp (the PETSc-free libraries are linked in, hidden):
// its lines go to the caller's sink, so `[solver] verbose` traces of 2D solves land where the
// program's do.
void attach(void (*host_trace_line)(std::string_view)) {
  if (host_trace_line != &nlrheo::trace_line)
    set_trace_sink([host_trace_line](std::string_view line) { host_trace_line(line); });
}

int world_size() {
  ensure_initialized();
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  return size;
}

constexpr petsc_module::Table kTable{
    petsc_module::kAbiVersion,
    sizeof(petsc_module::Table),
    &attach,
    &initialized,
    &world_size,
    &output_rank,
    &solve_scene2d,
    &destroy_solver2d_state,
    &solve_flow2d,
    &make_newton1d_snes,
};
}  // namespace

bool output_rank() {
  ensure_initialized();
  int rank = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  return rank == 0;
}

}  // namespace nlrheo::petsc

extern "C" __attribute__((visibility("default"))) const nlrheo::petsc_module::Table*
nlrheo_petsc_module_table() {
  return &nlrheo::petsc::kTable;
}
