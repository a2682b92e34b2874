# ---- nlrheo_core: errors, scene reader, output, plots, friction laws -------------------------
# Plot scripts and the default scenes are compiled into the program (see cmake/embed_text.cmake).
function(nlrheo_embed_text out array)
  string(REPLACE ";" "|" list "${ARGN}")
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DARRAY=${array} "-DFILES=${list}" -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    DEPENDS ${ARGN} ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    COMMENT "Embedding ${array}" VERBATIM)
endfunction()
set(PLOT_SCRIPTS  # looked up by file stem (io/plot.hpp)
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/calibration.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/dem_profiles.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/field.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/flow2d.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/predictions.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/profile.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/sweep.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/sweep2d.py
  ${CMAKE_CURRENT_SOURCE_DIR}/io/plots/threshold.py)
set(EMBEDDED_PLOTS ${CMAKE_BINARY_DIR}/generated/embedded_plots.hpp)
nlrheo_embed_text(${EMBEDDED_PLOTS} kPlotScripts ${PLOT_SCRIPTS})
set(EMBEDDED_SCENES ${CMAKE_BINARY_DIR}/generated/embedded_scenes.hpp)
# Looked up by file stem (embedded_scene("default")): the default solve scene, the DEM scenes a
# campaign may name as embedded:<stem>, and the default campaign of `nlrheo pipeline`.
nlrheo_embed_text(${EMBEDDED_SCENES} kDefaultScenes
  ${CMAKE_SOURCE_DIR}/data/scenes/shear_cell_frictional.toml
  ${CMAKE_SOURCE_DIR}/data/scenes/dem_shear_cell_frictional.toml
  ${CMAKE_SOURCE_DIR}/data/scenes/dem_shear_cell_frictionless.toml
  ${CMAKE_SOURCE_DIR}/data/campaigns/default.toml)

add_library(nlrheo_core
  core/memory.cpp
  core/param_reader.cpp
  io/output.cpp io/vtk.cpp
  io/plot.cpp ${EMBEDDED_PLOTS}
  scene/default_scenes.cpp ${EMBEDDED_SCENES}
  rheology/friction_law.cpp
  core/trace.cpp
  scene/scene.cpp
  scene/geometry_reader.cpp
  scene/geometries/annulus.cpp
  scene/geometries/chute.cpp
  scene/geometries/incline.cpp
  scene/geometries/planar_gravity.cpp
  scene/geometries/shear_cell.cpp
  scene/geometries/slab.cpp
  scene/scene2d.cpp
  scene/expression2d.cpp
  scene/flow2d.cpp
)
add_library(nlrheo::core ALIAS nlrheo_core)
nlrheo_silence_gcc12_restrict(io/plot.cpp)  # run_plot's " " + shell_quote(a)
add_dependencies(nlrheo_core nlrheo_version)  # the git revision, re-read at every build
target_include_directories(nlrheo_core PUBLIC
  ${CMAKE_SOURCE_DIR}/include ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(nlrheo_core PUBLIC fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE tomlplusplus::tomlplusplus)
# field2d expressions (Debian: libmuparser-dev): opened at run time by scene/expression2d.cpp, so
# that processes without a 2D scene do not load it and its OpenMP runtime; only its header is used.
find_package(muparser REQUIRED)
get_target_property(NLRHEO_MUPARSER_SONAME muparser::muparser IMPORTED_SONAME_NONE)
if(NOT NLRHEO_MUPARSER_SONAME)
  get_target_property(NLRHEO_MUPARSER_SONAME muparser::muparser IMPORTED_SONAME_RELEASE)
endif()
if(NOT NLRHEO_MUPARSER_SONAME)
  message(FATAL_ERROR "muparser::muparser names no IMPORTED_SONAME: cannot tell which file to open")
endif()
target_include_directories(nlrheo_core SYSTEM PRIVATE
  $<TARGET_PROPERTY:muparser::muparser,INTERFACE_INCLUDE_DIRECTORIES>)
set_property(SOURCE scene/expression2d.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  NLRHEO_MUPARSER_SONAME="${NLRHEO_MUPARSER_SONAME}")
target_link_libraries(nlrheo_core PRIVATE ${CMAKE_DL_LIBS})

# ---- nlrheo_dem: the 2D DEM kernel (no PETSc, no SUNDIALS) -----------------------------------
add_library(nlrheo_dem
  dem/checkpoint.cpp dem/incline.cpp dem/incline_outputs.cpp dem/job.cpp dem/job_outputs.cpp
  dem/job_schedule.cpp dem/kernel_avx2.cpp dem/kernel_avx512.cpp dem/kernel_baseline.cpp
  dem/kernel_select.cpp dem/lammps_data.cpp dem/measure.cpp dem/neighbour_list.cpp
  dem/shear_cell.cpp dem/state_transfer.cpp dem/step_loop.cpp dem/system.cpp dem/thread_shares.cpp
  dem/walls.cpp)
add_library(nlrheo::dem ALIAS nlrheo_dem)
target_link_libraries(nlrheo_dem PUBLIC nlrheo_core Threads::Threads)
# sqrt as one instruction (no errno branch); results are the same, sqrt is exactly rounded.
# No contraction of a*b+c into a fused multiply-add: every kernel width must round alike.
target_compile_options(nlrheo_dem PRIVATE -fno-math-errno -ffp-contract=off)
# The wider pair loops (src/dem/kernel.hpp) get their instruction sets per file; which one
# runs is decided at run time from the CPU, so the library itself needs only the baseline.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/dem/kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS -mavx2)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/dem/kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS -mavx512f)
endif()

# ---- nlrheo_calibration: fits (Eigen; no PETSc, no SUNDIALS) ---------------------------------
add_library(nlrheo_calibration
  calibration/block_errors.cpp calibration/calibrate_steps.cpp calibration/calibration_json.cpp
  calibration/calibration_summary.cpp calibration/least_squares.cpp calibration/ngf_fit.cpp
  calibration/mu_c_table.cpp calibration/profile_fit.cpp calibration/profile_inputs.cpp calibration/rate_windows.cpp
  calibration/rheology_fit.cpp calibration/threshold_fit.cpp)
add_library(nlrheo::calibration ALIAS nlrheo_calibration)
target_link_libraries(nlrheo_calibration PUBLIC nlrheo_core Eigen3::Eigen)
