#include "nlrheo/solvers/newton1d.hpp"

#include <limits>

#include <fmt/format.h>

#include "newton1d_impl.hpp"
#include "nlrheo/core/error.hpp"

namespace nlrheo {

Newton1D::Newton1D(const Discretization1D& disc, NewtonOptions options)
    : impl_(std::make_unique<Impl>(disc, options)) {
  // A lone process on the serial path never needs PETSc: the module is loaded only for the
  // PETSc path (and to count the ranks of an MPI launch).
  auto& m = *impl_;
  if (disc.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()) || disc.size() < 3)
    throw InputError(
        fmt::format("grid.n = {}: must be in [3, 2^31) for PETSc's 32-bit indices", disc.size()));
  m.one_rank = petsc_module::alone_and_uninitialized() || petsc_module::table().world_size() == 1;
  m.use_serial = Impl::choose_backend(options.backend, m.one_rank);
  if (!m.use_serial) m.create_snes();
}

Newton1D::~Newton1D() = default;

void Newton1D::set_discretization(const Discretization1D& disc) {
  if (disc.size() != impl_->tri.size()) throw NumericalError("Newton1D: discretisation size changed");
  impl_->disc = &disc;
}

NewtonResult Newton1D::solve(std::span<double> s) { return solve(s, SolveControl{}); }

NewtonResult Newton1D::solve(std::span<double> s, SolveControl control) {
  auto& m = *impl_;
  m.control = control;
  if (s.size() != m.disc->size()) throw NumericalError("Newton1D: initial guess size differs from the grid");
  if (m.use_serial) return m.solve_serial(s);  // newton1d_serial.cpp: never needs the module
  NewtonResult r = m.solve_snes(s);
  r.backend = "petsc";
  return r;
}

}  // namespace nlrheo
