# ---- the Python module `nlrheo` (pybind11) ------------------------------------------------------
# build/python/nlrheo/ holds the package (python/nlrheo/*.py, copied at build time) and the
# extension _core; `PYTHONPATH=build/python python3 -c "import nlrheo"` finds it. Built for the
# interpreter the tests use (Python3_EXECUTABLE, found in the top-level CMakeLists.txt).
set(NLRHEO_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/nlrheo)
pybind11_add_module(nlrheo_python MODULE NO_EXTRAS src/module.cpp src/dem_calibrate.cpp src/scene_check.cpp)  # NO_EXTRAS: no LTO (slow links)
set_target_properties(nlrheo_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${NLRHEO_PYTHON_DIR})
target_link_libraries(nlrheo_python PRIVATE nlrheo_app nlrheo_pipeline tomlplusplus::tomlplusplus)

set(NLRHEO_PYTHON_FILES __init__.py dem.py)
foreach(f ${NLRHEO_PYTHON_FILES})
  add_custom_command(TARGET nlrheo_python POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/nlrheo/${f} ${NLRHEO_PYTHON_DIR}/${f})
endforeach()
