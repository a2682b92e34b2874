# ---- nlrheo_estimators: the calibration steps that need the continuum solver --------------------
# The forward model of a measured profile (the law solved in its measured stresses), the
# estimators of nu and of NGF's A that fit solved profiles (whole profile, bulk creep, with the
# model solved given by a BulkLaw), and one calibration run (steps 1-4). Above the solvers and the
# solver-free fits of nlrheo_calibration; below the pipeline and the program.
add_library(nlrheo_estimators
  bulk_creep_fit.cpp
  bulk_creep_model.cpp
  bulk_law.cpp
  calibration_run.cpp
  joint_fit.cpp
  joint_fit_json.cpp
  joint_inputs.cpp
  ngf_estimates.cpp
  nonlinear_fit.cpp
  nu_estimates.cpp
  profile_model.cpp
)
add_library(nlrheo::estimators ALIAS nlrheo_estimators)
target_link_libraries(nlrheo_estimators PUBLIC nlrheo_solvers nlrheo_calibration)
