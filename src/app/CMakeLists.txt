# ---- nlrheo_app: the commands' work without their argument parsing ----------------------------
# What `nlrheo solve` and `nlrheo sweep` write, shared by the command line (src/cli) and the
# Python module (python/), so both write the same files.
add_library(nlrheo_app outputs.cpp resources.cpp)
add_library(nlrheo::app ALIAS nlrheo_app)
target_link_libraries(nlrheo_app PUBLIC nlrheo_solvers)
