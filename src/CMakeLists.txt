# ---- nlrheo_core: errors, scene reader, output, plots, friction laws -------------------------
file(GLOB PLOT_SCRIPTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/*.py)
set(EMBEDDED_PLOTS ${CMAKE_BINARY_DIR}/generated/embedded_plots.hpp)
string(REPLACE ";" "|" PLOT_SCRIPT_LIST "${PLOT_SCRIPTS}")  # a ';' would split the argument
add_custom_command(
  OUTPUT ${EMBEDDED_PLOTS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMBEDDED_PLOTS} "-DSCRIPTS=${PLOT_SCRIPT_LIST}" -P ${CMAKE_SOURCE_DIR}/cmake/embed_plots.cmake
  DEPENDS ${PLOT_SCRIPTS} ${CMAKE_SOURCE_DIR}/cmake/embed_plots.cmake
  COMMENT "Embedding plot scripts" VERBATIM)

add_library(nlrheo_core
  scene/param_reader.cpp
  io/output.cpp
  io/plot.cpp ${EMBEDDED_PLOTS}
  rheology/friction_law.cpp
  scene/scene.cpp
)
add_library(nlrheo::core ALIAS nlrheo_core)
target_include_directories(nlrheo_core PUBLIC
  ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(nlrheo_core PUBLIC fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus)

# ---- nlrheo_dem: the 2D DEM kernel (no PETSc, no SUNDIALS) -----------------------------------
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dem/*.cpp)
if(DEM_SOURCES)
  add_library(nlrheo_dem ${DEM_SOURCES})
  add_library(nlrheo::dem ALIAS nlrheo_dem)
  target_link_libraries(nlrheo_dem PUBLIC nlrheo_core Threads::Threads)
endif()

# ---- nlrheo_calibration: fits (Eigen; no PETSc, no SUNDIALS) ---------------------------------
file(GLOB CALIBRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/calibration/*.cpp)
if(CALIBRATION_SOURCES)
  add_library(nlrheo_calibration ${CALIBRATION_SOURCES})
  add_library(nlrheo::calibration ALIAS nlrheo_calibration)
  target_link_libraries(nlrheo_calibration PUBLIC nlrheo_core Eigen3::Eigen)
endif()
