#pragma once
// The PETSc module's side of petsc_module.hpp: the functions its table points to. Only the
// module's own files (petsc_entry.cpp, solve2d.cpp, flow2d_newton.cpp, newton1d_snes.cpp)
// include this; everything else calls the public names, which forward through the table.
#include <memory>
#include <vector>

#include "petsc_module.hpp"

namespace nlrheo::petsc {

Solution2D solve_scene2d(const Scene2D& scene, bool on_world, const std::vector<double>* start,
                         Solver2DContext* context);
void destroy_solver2d_state(Solver2DContext::State* state);
FlowSolution solve_flow2d(const FlowScene& scene, bool on_world, const std::vector<double>* start);
bool output_rank();
std::unique_ptr<petsc_module::Newton1DSnes> make_newton1d_snes(petsc_module::Newton1DHost& host,
                                                               bool one_rank);

}  // namespace nlrheo::petsc
