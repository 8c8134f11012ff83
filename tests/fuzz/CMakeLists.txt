# libFuzzer targets for starsim's input readers (scenario TOML, CSV, JSON).
#
# A standalone CMake project, configured on its own with clang:
#   cmake -S tests/fuzz -B /path/to/build-fuzz -DCMAKE_CXX_COMPILER=clang++
#   cmake --build /path/to/build-fuzz
# (scripts/fuzz.sh does this and runs the targets). It pulls in the repository's
# top-level project with tests and benchmarks off, so the libraries are built
# exactly as in the normal build, but with every translation unit instrumented
# (-fsanitize=fuzzer-no-link,address,undefined). Only the libraries the fuzz
# targets link are built (EXCLUDE_FROM_ALL).
cmake_minimum_required(VERSION 3.25)

if(NOT CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  # Included from another project (add_subdirectory(tests/fuzz)): that project
  # already has the starsim targets and must compile them with
  # -fsanitize=fuzzer-no-link,... itself; only the fuzz executables are added.
  set(_starsim_fuzz_embedded ON)
else()
  project(starsim_fuzz LANGUAGES CXX)
  set(_starsim_fuzz_embedded OFF)
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "starsim_fuzz needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

get_filename_component(STARSIM_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
set(STARSIM_FUZZ_SANITIZERS "address,undefined" CACHE STRING "Sanitizers besides fuzzer")

if(NOT _starsim_fuzz_embedded)
  if(NOT CMAKE_BUILD_TYPE)
    # -O1 with line tables: fast enough to fuzz, readable stack traces.
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -gline-tables-only" CACHE STRING "" FORCE)

  # Instrument everything (libraries and targets); UB aborts so libFuzzer sees it.
  string(APPEND CMAKE_CXX_FLAGS
    " -fsanitize=fuzzer-no-link,${STARSIM_FUZZ_SANITIZERS} -fno-sanitize-recover=all"
    " -fno-omit-frame-pointer")
  add_link_options(-fsanitize=${STARSIM_FUZZ_SANITIZERS})

  # The library: the top-level project, without its tests, benchmarks or its own
  # sanitizer switch (we set the flags above).
  set(STARSIM_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(STARSIM_BUILD_BENCH OFF CACHE BOOL "" FORCE)
  set(STARSIM_SANITIZE OFF CACHE BOOL "" FORCE)
  add_subdirectory(${STARSIM_ROOT} starsim EXCLUDE_FROM_ALL)
endif()

# starsim_add_fuzzer(NAME SOURCE LIBS ...)
function(starsim_add_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${STARSIM_FUZZ_SANITIZERS})
  set_target_properties(${name} PROPERTIES CXX_STANDARD 20 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
endfunction()

starsim_add_fuzzer(fuzz_scenario fuzz_scenario.cpp starsim::scene starsim::render)
starsim_add_fuzzer(fuzz_microstep_scenario fuzz_microstep_scenario.cpp starsim::experiments)
starsim_add_fuzzer(fuzz_csv fuzz_csv.cpp starsim::io)
starsim_add_fuzzer(fuzz_json fuzz_json.cpp starsim::analysis)
starsim_add_fuzzer(fuzz_bsc fuzz_bsc.cpp starsim::sky)
starsim_add_fuzzer(fuzz_catalogue_csv fuzz_catalogue_csv.cpp starsim::sky)
starsim_add_fuzzer(fuzz_frame fuzz_frame.cpp starsim::io starsim::analysis)
starsim_add_fuzzer(fuzz_sweep fuzz_sweep.cpp starsim::study)
starsim_add_fuzzer(fuzz_baseline fuzz_baseline.cpp starsim::study)
starsim_add_fuzzer(fuzz_calibration fuzz_calibration.cpp starsim::calibrate)
starsim_add_fuzzer(fuzz_starmap_scenario fuzz_starmap_scenario.cpp starsim::starmap)
