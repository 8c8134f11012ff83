# One Catch2 (v2) executable per module; each TEST_CASE is its own ctest test.
add_library(starsim_catch_main STATIC catch_main.cpp)
target_link_libraries(starsim_catch_main PUBLIC Catch2::Catch2)

# starsim_add_test(NAME SOURCES a.cpp b.cpp LIBS starsim::optics ...)
function(starsim_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE starsim_catch_main ${T_LIBS})
  target_compile_definitions(${name} PRIVATE
    STARSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STARSIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  catch_discover_tests(${name} TEST_PREFIX "${name}: " PROPERTIES TIMEOUT 600)
endfunction()

foreach(_m core optics detector io analysis sim experiments)
  add_subdirectory(${_m})
endforeach()

# The installed CMake package works for a downstream project (skipped in
# sanitizer builds, whose static libraries need the sanitizer runtime).
if(NOT STARSIM_SANITIZE)
  add_test(NAME consumer_package_builds
    COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
            -DWORK=${PROJECT_BINARY_DIR}/tests/consumer-work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(consumer_package_builds PROPERTIES TIMEOUT 900)
endif()
