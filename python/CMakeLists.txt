# ---- the Python module `nlrheo` (pybind11) ------------------------------------------------------
# build/python/nlrheo/ holds the whole package: python/nlrheo/*.py (copied at build time), the
# extension _core and the example scenes data/scenes/*.toml (nlrheo/scenes/, nlrheo.example_scene).
# `PYTHONPATH=build/python python3 -c "import nlrheo"` finds it, and `pip install .` zips this
# same folder into the wheel (python/build_backend/nlrheo_build.py), so the installed package
# reads nothing from the source tree (plot scripts and default scenes are compiled into _core).
# Built for the interpreter the tests use (Python3_EXECUTABLE, found in the top-level CMakeLists.txt).
set(NLRHEO_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/nlrheo)
pybind11_add_module(nlrheo_python MODULE NO_EXTRAS  # NO_EXTRAS: no LTO (slow links)
  src/module.cpp src/dem_calibrate.cpp src/scene_check.cpp src/solve2d.cpp)
set_target_properties(nlrheo_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${NLRHEO_PYTHON_DIR})
target_link_libraries(nlrheo_python PRIVATE nlrheo_app nlrheo_pipeline tomlplusplus::tomlplusplus)
# The PETSc module (solvers/petsc_module.hpp) next to _core, where _core looks for it first; the
# wheel takes it along with every .so of the package folder. Copied whenever the module is
# rebuilt (a change in the module alone does not relink _core, so a POST_BUILD step of _core
# left a stale copy: the Python tests then ran the previous module).
add_custom_command(OUTPUT ${NLRHEO_PYTHON_DIR}/${CMAKE_SHARED_MODULE_PREFIX}nlrheo_petsc${CMAKE_SHARED_MODULE_SUFFIX}
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:nlrheo_petsc> ${NLRHEO_PYTHON_DIR}/
  DEPENDS nlrheo_petsc)
add_custom_target(nlrheo_python_petsc_module ALL DEPENDS ${NLRHEO_PYTHON_DIR}/${CMAKE_SHARED_MODULE_PREFIX}nlrheo_petsc${CMAKE_SHARED_MODULE_SUFFIX})
add_dependencies(nlrheo_python nlrheo_python_petsc_module)

set(NLRHEO_PYTHON_FILES __init__.py dem.py fields.py)
foreach(f ${NLRHEO_PYTHON_FILES})
  add_custom_command(TARGET nlrheo_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/nlrheo/${f} ${NLRHEO_PYTHON_DIR}/${f})
endforeach()
# The scenes, re-globbed at configure time (a new scene file needs a cmake run, as any new file).
file(GLOB NLRHEO_PYTHON_SCENES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/data/scenes/*.toml)
add_custom_command(TARGET nlrheo_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E make_directory ${NLRHEO_PYTHON_DIR}/scenes
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${NLRHEO_PYTHON_SCENES} ${NLRHEO_PYTHON_DIR}/scenes/)
