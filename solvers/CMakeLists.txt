# ---- nlrheo_solvers: the numerical layer (PETSc SNES, SUNDIALS pseudo-time, Eigen) ------------
file(GLOB SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(nlrheo_solvers ${SOLVER_SOURCES})
add_library(nlrheo::solvers ALIAS nlrheo_solvers)
target_link_libraries(nlrheo_solvers
  PUBLIC nlrheo_core nlrheo_calibration Eigen3::Eigen
  PRIVATE PkgConfig::PETSC MPI::MPI_C SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::nvecparallel_shared
          SUNDIALS::sunmatrixband_shared SUNDIALS::sunlinsolband_shared)
