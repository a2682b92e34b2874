add_executable(nlrheo
  calibrate_command.cpp
  calibrate_incline.cpp
  calibrate_joint.cpp
  dem_command.cpp
  main.cpp
  pipeline_command.cpp
  process_pool.cpp
  predict_command.cpp
  solve_command.cpp
  sweep_command.cpp
  sweep_common.cpp
  sweep_2d.cpp
  sweep_field2d.cpp
  sweep_flow2d.cpp
  sweep_grid.cpp
  threshold_command.cpp
)
target_link_libraries(nlrheo PRIVATE nlrheo_pipeline nlrheo_app CLI11::CLI11)
# The program links neither PETSc nor MPI (tests/unit/check_no_petsc.sh checks its NEEDED list):
# a 2D scene or an MPI launch opens the PETSc module (solvers/petsc_module.hpp), built with it.
add_dependencies(nlrheo nlrheo_petsc)
install(TARGETS nlrheo RUNTIME DESTINATION bin)  # the module goes to lib/nlrheo/ (solvers/)
