# ---- nlrheo_pipeline: campaigns (DEM -> calibrate -> predict -> report) ------------------------
# The one library that sees all others: it only orchestrates them.
add_library(nlrheo_pipeline
  campaign_file.cpp
  joint_calibration.cpp
  model_comparison.cpp
  mu_c_report.cpp
  pipeline.cpp
  predict.cpp
  predict_incline.cpp
  report.cpp
)
add_library(nlrheo::pipeline ALIAS nlrheo_pipeline)
target_link_libraries(nlrheo_pipeline
  PUBLIC nlrheo_estimators nlrheo_solvers nlrheo_dem nlrheo_calibration Threads::Threads
  PRIVATE tomlplusplus::tomlplusplus)
