file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(nlrheo ${CLI_SOURCES})
target_link_libraries(nlrheo PRIVATE nlrheo_pipeline nlrheo_app CLI11::CLI11)
