cmake_minimum_required(VERSION 3.25)
project(nlrheo VERSION 0.1.0 LANGUAGES C CXX)

# nlrheo: non-local rheology of dense granular flows (Bouzid et al., PRL 111, 238301, 2013).
#
# Targets, and the dependency rule the build enforces:
#   nlrheo_core         errors, scene reader, output writers, friction laws   (fmt, toml++, json)
#   nlrheo_dem          the 2D DEM kernel                      (core only: no PETSc, no SUNDIALS)
#   nlrheo_calibration  profile fits, mu(I) and nu fits        (core + Eigen: no PETSc, no SUNDIALS)
#   nlrheo_solvers      1D/2D discretisations, SNES, pseudo-time (core + PETSc + SUNDIALS + Eigen)
#   nlrheo_app          the solve and sweep output folders (solvers), shared by the CLI and Python
#   nlrheo              the command-line program (all of the above)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ccache (Debian's, installed by scripts/setup.sh) as the compiler launcher when present: a clean
# clone (CI builds twice: Release and the sanitizer build) then recompiles only what changed since
# the cache, which lives outside the clone (ccache's default, ~/.cache/ccache).
find_program(NLRHEO_CCACHE ccache)
# CCACHE_BASEDIR and CCACHE_NOHASHDIR make the hashes independent of the clone's folder, so a clone
# elsewhere hits the cache too.
if(NLRHEO_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(nlrheo_launcher ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
                      ${NLRHEO_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${nlrheo_launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${nlrheo_launcher})
endif()

include(CTest)
find_package(PkgConfig REQUIRED)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED)
find_package(Threads REQUIRED)
find_package(MPI REQUIRED COMPONENTS C)   # PETSc is built with OpenMPI; its .pc file omits mpi.h
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
# The Python module (python/) and its tests: Debian's /usr/bin/python3 (setup.sh installs numpy,
# pytest and pybind11 for it) unless another interpreter is asked for.
if(EXISTS /usr/bin/python3 AND NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 REQUIRED CONFIG)

# CI builds with both options on (.ci/run); a developer's build is unaffected by either.
option(NLRHEO_WERROR "Treat warnings in nlrheo's own code as errors" OFF)
option(NLRHEO_SANITIZE "Instrument with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
# Every library is linked into the Python module (python/) as well as into the program, so all
# code is position independent; -fno-semantic-interposition keeps GCC's inlining (and with it
# every floating-point result) as without -fPIC.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-fno-semantic-interposition)
if(NLRHEO_WERROR)
  # The libraries' headers come in as system headers (imported targets), so their own warnings
  # are not reported; a warning about library code inlined into ours can be (see below).
  add_compile_options(-Werror)
endif()
# GCC 12 inlines `"literal" + std::string&&` at -O2 and then reports -Wrestrict on a memcpy in
# libstdc++ (char_traits.h) for sizes near 2^63 that no string can have: a false positive of
# that compiler. nlrheo_silence_gcc12_restrict(<files>) turns -Wrestrict off for the files it
# fires in only (an NLRHEO_WERROR build names them); every other file keeps the warning.
function(nlrheo_silence_gcc12_restrict)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -Wno-restrict)
  endif()
endfunction()
if(NLRHEO_SANITIZE)
  # Every undefined behaviour stops the process (a failed test, not a line in a log); frame
  # pointers keep the reports' stacks whole at -O2.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Version and git revision are baked into one generated header; summaries echo them. The
# revision is re-read at every build (cmake/git_revision.cmake), not only at configure time.
set(NLRHEO_VERSION_ARGS -DSRC=${CMAKE_SOURCE_DIR} -DIN=${CMAKE_SOURCE_DIR}/include/nlrheo/core/version.hpp.in
  -DOUT=${CMAKE_BINARY_DIR}/generated/nlrheo/core/version.hpp -DPROJECT_VERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${NLRHEO_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake)
add_custom_target(nlrheo_version
  COMMAND ${CMAKE_COMMAND} ${NLRHEO_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/nlrheo/core/version.hpp
  COMMENT "git revision for the version header" VERBATIM)

add_subdirectory(src)
add_subdirectory(solvers)
add_subdirectory(src/estimators)
add_subdirectory(src/app)
add_subdirectory(src/pipeline)
add_subdirectory(src/cli)
add_subdirectory(python)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(benchmarks)
