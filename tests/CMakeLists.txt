# One GoogleTest executable per folder; the folder name is the ctest label:
#   unit, solver, solver2d, dem, calibration, cli, pipeline, mpi, python  (default run)     slow (own command: ctest -L slow)
find_package(GTest REQUIRED)
include(GoogleTest)

# nlrheo_test_suite(<label> LINK <libraries> SOURCES <files in tests/<label>/>)
# The sources are listed, not globbed: a test file left out of its list is a visible diff, and
# one that goes missing fails the configure step instead of shrinking the suite.
function(nlrheo_test_suite label)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LINK;SOURCES")
  list(TRANSFORM arg_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/${label}/)
  add_executable(test_${label} ${arg_SOURCES})
  target_link_libraries(test_${label} PRIVATE ${arg_LINK} GTest::gtest_main)
  target_include_directories(test_${label} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  add_dependencies(test_${label} nlrheo_petsc)  # opened by any 2D solve (solvers/petsc_module.hpp)
  target_compile_definitions(test_${label} PRIVATE
    NLRHEO_SOURCE_DIR="${CMAKE_SOURCE_DIR}" NLRHEO_BINARY="$<TARGET_FILE:nlrheo>")
  # NO_PRETTY_VALUES: the parameterised suites name their cases; no raw parameter bytes in ctest names.
  gtest_discover_tests(test_${label} NO_PRETTY_VALUES PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

nlrheo_test_suite(unit LINK nlrheo_core
  SOURCES
  test_friction_law.cpp
  test_param_reader.cpp
)
nlrheo_test_suite(solver LINK nlrheo_solvers
  SOURCES
  test_compact6.cpp
  test_convergence_order.cpp
  test_geometries.cpp
  test_hard_cases.cpp
  test_jacobian.cpp
  test_line_search_bt.cpp
  test_newton_backends.cpp
  test_newton_backtracking.cpp
  test_ngf.cpp
  test_relaxation_length.cpp
  test_shear_cell.cpp
  test_sweep.cpp
  test_sweep_reference.cpp
  test_threshold.cpp
  test_trace.cpp
  test_tridiagonal.cpp
)
nlrheo_test_suite(solver2d LINK nlrheo_app  # app: the outputs of `nlrheo solve`
  SOURCES
  test_flow2d.cpp
  test_certifying_step.cpp
  test_coarse_operators.cpp
  test_grid_sequence2d.cpp
  test_ngf2d.cpp
  test_solver2d.cpp
  test_solver2d_context.cpp
)
nlrheo_test_suite(dem LINK nlrheo_dem
  SOURCES
  test_checkpoint.cpp
  test_collision.cpp
  test_conservation.cpp
  test_friction.cpp
  test_incline.cpp
  test_job_reports.cpp
  test_shear_cell.cpp
  test_shear_cell_scene.cpp
  test_walls.cpp
)
nlrheo_test_suite(calibration LINK nlrheo_calibration nlrheo_estimators nlrheo_solvers  # solver: synthetic profiles
  SOURCES
  test_block_errors.cpp
  test_calibrate_steps.cpp
  test_calibration_summary.cpp
  test_calibration_options.cpp
  test_headline_estimate.cpp
  test_joint_fit.cpp
  test_least_squares.cpp
  test_mu_c_table.cpp
  test_ngf_estimators.cpp
  test_ngf_fit.cpp
  test_nonlinear_fit.cpp
  test_nu_estimators.cpp
  test_profile_fit.cpp
  test_rheology_fit.cpp
  test_threshold_fit.cpp
)
nlrheo_test_suite(cli LINK nlrheo_core
  SOURCES
  test_absurd_values.cpp
  test_calibrate_cli.cpp
  test_calibrate_defaults.cpp
  test_calibrate_joint_cli.cpp
  test_cli.cpp
  test_flow2d_cli.cpp
  test_dem_incline_cli.cpp
  test_fuzz_scenes.cpp
  test_messages.cpp
  test_mu_c_table_cli.cpp
  test_pipeline_plan.cpp
  test_sweep_cli.cpp
  test_predict_cli.cpp
)
add_dependencies(test_cli nlrheo)  # the tests run the program
# The PETSc split (docs/architecture.md#petsc-module): no PETSc/MPI in the program's or the Python
# extension's libraries; the installed tree finds its module (cmake --install into a temporary prefix).
add_test(NAME cli.petsc_split COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_petsc_split.sh ${CMAKE_BINARY_DIR}
  $<TARGET_FILE:nlrheo> $<TARGET_FILE:nlrheo_python> $<TARGET_FILE:nlrheo_petsc> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.petsc_split PROPERTIES LABELS cli TIMEOUT 120)
nlrheo_silence_gcc12_restrict(cli/test_calibrate_cli.cpp)  # "u" + std::to_string(k), " " + f.string()
nlrheo_test_suite(pipeline LINK nlrheo_pipeline
  SOURCES
  test_joint_pipeline.cpp
  test_ngf_comparison.cpp
  test_pipeline.cpp
)
nlrheo_test_suite(slow LINK nlrheo_pipeline
  SOURCES
  test_dem_slow.cpp
  test_hard_matrix_full.cpp
  test_pipeline_default.cpp
)

# mpi: the 2D solver on two ranks against one rank (issue 5). OpenMPI refuses root without the
# two variables; --oversubscribe lets 2 ranks run on any machine.
find_program(NLRHEO_MPIEXEC NAMES mpirun mpiexec REQUIRED)
add_executable(test_mpi
  mpi/test_mpi.cpp
)
target_include_directories(test_mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/solver2d ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_compile_definitions(test_mpi PRIVATE OMPI_SKIP_MPICXX=1)  # C API only, as PETSc
target_link_libraries(test_mpi PRIVATE nlrheo_solvers MPI::MPI_C GTest::gtest_main)
add_dependencies(test_mpi nlrheo_petsc)
add_test(NAME mpi.two_ranks COMMAND ${NLRHEO_MPIEXEC} -n 2 --oversubscribe $<TARGET_FILE:test_mpi>)
set_tests_properties(mpi.two_ranks PROPERTIES LABELS mpi TIMEOUT 120
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The Python module (python/): pytest against the command line (label python; tests/python/).
add_test(NAME python.pytest
  COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
set_tests_properties(python.pytest PROPERTIES LABELS python
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;NLRHEO_SOURCE_DIR=${CMAKE_SOURCE_DIR};NLRHEO_BINARY=$<TARGET_FILE:nlrheo>")

# The library layers (docs/architecture.md): no file includes a header of a layer above its own.
add_test(NAME unit.layers COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_layers.py ${CMAKE_SOURCE_DIR})
set_tests_properties(unit.layers PROPERTIES LABELS unit)

# The tree as .clang-format says (clang-format 14, Debian 12's; skipped without it).
add_test(NAME unit.format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/unit/check_format.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(unit.format PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
