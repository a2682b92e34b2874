# One GoogleTest executable per folder; the folder name is the ctest label:
#   unit, solver, solver2d, dem, calibration, cli, pipeline  (default run)     slow (own command: ctest -L slow)
find_package(GTest REQUIRED)
include(GoogleTest)

set(NLRHEO_TEST_LINK_unit nlrheo_core)
set(NLRHEO_TEST_LINK_solver nlrheo_solvers)
set(NLRHEO_TEST_LINK_dem nlrheo_dem)
set(NLRHEO_TEST_LINK_calibration nlrheo_calibration nlrheo_solvers)  # solver: synthetic profiles
set(NLRHEO_TEST_LINK_cli nlrheo_core)
set(NLRHEO_TEST_LINK_solver2d nlrheo_solvers)
set(NLRHEO_TEST_LINK_pipeline nlrheo_pipeline)
set(NLRHEO_TEST_LINK_slow nlrheo_pipeline)

foreach(label unit solver solver2d dem calibration cli pipeline slow)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(NOT sources)
    continue()
  endif()
  add_executable(test_${label} ${sources})
  target_link_libraries(test_${label} PRIVATE ${NLRHEO_TEST_LINK_${label}} GTest::gtest_main)
  target_compile_definitions(test_${label} PRIVATE
    NLRHEO_SOURCE_DIR="${CMAKE_SOURCE_DIR}" NLRHEO_BINARY="$<TARGET_FILE:nlrheo>")
  if(label STREQUAL "cli")
    add_dependencies(test_cli nlrheo)
  endif()
  # NO_PRETTY_VALUES: the parameterised suites name their cases; no raw parameter bytes in ctest names.
  gtest_discover_tests(test_${label} NO_PRETTY_VALUES PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endforeach()

# mpi: the 2D solver on two ranks against one rank (issue 5). OpenMPI refuses root without the
# two variables; --oversubscribe lets 2 ranks run on any machine.
file(GLOB MPI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*.cpp)
if(MPI_TEST_SOURCES)
  find_program(NLRHEO_MPIEXEC NAMES mpirun mpiexec REQUIRED)
  add_executable(test_mpi ${MPI_TEST_SOURCES})
  target_include_directories(test_mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/solver2d)
  target_compile_definitions(test_mpi PRIVATE OMPI_SKIP_MPICXX=1)  # C API only, as PETSc
  target_link_libraries(test_mpi PRIVATE nlrheo_solvers MPI::MPI_C GTest::gtest_main)
  add_test(NAME mpi.two_ranks COMMAND ${NLRHEO_MPIEXEC} -n 2 --oversubscribe $<TARGET_FILE:test_mpi>)
  set_tests_properties(mpi.two_ranks PROPERTIES LABELS mpi TIMEOUT 120
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
endif()
