# Writes the version header with the git revision of the source tree *now*, at every build (a
# revision taken at configure time goes stale with every commit, and run.json files would name
# code that did not run). "-dirty" is appended when tracked files differ from HEAD. Script mode:
#   cmake -DSRC=dir -DIN=version.hpp.in -DOUT=version.hpp -DPROJECT_VERSION=x.y.z -P git_revision.cmake
# configure_file rewrites OUT only when its content changes, so an unchanged revision rebuilds nothing.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${SRC}
  OUTPUT_VARIABLE NLRHEO_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT NLRHEO_GIT_REVISION)
  set(NLRHEO_GIT_REVISION "unknown")
else()
  execute_process(COMMAND git diff --quiet HEAD -- WORKING_DIRECTORY ${SRC} RESULT_VARIABLE dirty ERROR_QUIET)
  if(NOT dirty EQUAL 0)
    string(APPEND NLRHEO_GIT_REVISION "-dirty")
  endif()
endif()
configure_file(${IN} ${OUT} @ONLY)
