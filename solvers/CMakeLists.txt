# ---- nlrheo_solvers: the numerical layer without PETSc or MPI (SUNDIALS pseudo-time, Eigen) ----
# Everything that needs PETSc or MPI is in the PETSc module below, opened at run time
# (petsc_module.hpp, docs/architecture.md#petsc-module): no program or library that links
# nlrheo_solvers loads PETSc's ~110 shared libraries until a scene asks for them.
add_library(nlrheo_solvers
  convergence.cpp
  discretization1d.cpp
  discretization2d.cpp
  flow2d_guess.cpp
  flow2d_report.cpp
  grid_sequence2d.cpp
  solve2d_common.cpp
  newton1d.cpp
  newton1d_serial.cpp
  ngf1d.cpp
  petsc_module.cpp
  pseudo_time.cpp
  report.cpp
  report2d.cpp
  solve1d.cpp
  sweep.cpp
  threshold.cpp
  tridiagonal.cpp
)
add_library(nlrheo::solvers ALIAS nlrheo_solvers)
target_link_libraries(nlrheo_solvers
  PUBLIC nlrheo_core nlrheo_calibration Eigen3::Eigen
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixband_shared
          SUNDIALS::sunlinsolband_shared ${CMAKE_DL_LIBS})

# ---- nlrheo_petsc: the PETSc module (libnlrheo_petsc.so, dlopen'ed) ---------------------------
# The 2D solvers (field2d, split_bottom, channel), the 1D solver's SNES path and MPI. A MODULE:
# nothing links it; petsc_module.cpp finds it next to the binary, in ../lib/nlrheo/, in the
# install prefix or in this build tree. Its copy of the PETSc-free libraries is hidden
# (--exclude-libs), so the only symbol it exports is nlrheo_petsc_module_table.
add_library(nlrheo_petsc MODULE
  flow2d_level.cpp
  flow2d_newton.cpp
  newton1d_snes.cpp
  newton2d.cpp
  newton2d_gradient.cpp
  newton2d_march.cpp
  ngf2d.cpp
  petsc_entry.cpp
  petsc_support.cpp
  solve2d.cpp
)
set_target_properties(nlrheo_petsc PROPERTIES
  OUTPUT_NAME nlrheo_petsc CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/nlrheo)
target_link_libraries(nlrheo_petsc
  PRIVATE nlrheo_solvers PkgConfig::PETSC MPI::MPI_C SUNDIALS::cvode_shared SUNDIALS::nvecparallel_shared)
target_link_options(nlrheo_petsc PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
# Installed as <prefix>/lib/nlrheo/ (not the multiarch libdir): petsc_module.cpp looks in
# <program's folder>/../lib/nlrheo/, so a moved prefix still finds it; then in the configured
# prefix and in this build tree.
set_property(SOURCE petsc_module.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  NLRHEO_PETSC_MODULE_INSTALLED="${CMAKE_INSTALL_PREFIX}/lib/nlrheo/libnlrheo_petsc.so"
  NLRHEO_PETSC_MODULE_BUILT="$<TARGET_FILE:nlrheo_petsc>")
install(TARGETS nlrheo_petsc LIBRARY DESTINATION lib/nlrheo)
