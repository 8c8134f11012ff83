cmake_minimum_required(VERSION 3.25)
project(starsim VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Physics-based star image simulator for star-sensor engineering")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STARSIM_BUILD_TESTS "Build the Catch2 tests" ON)
option(STARSIM_BUILD_BENCH "Build the benchmarks" ON)
option(STARSIM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(STARSIM_BUILD_PYTHON "Build the Python module pystarsim (pybind11-dev, python3-dev)" ON)

add_compile_options(-Wall -Wextra)
if(STARSIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/StarsimDependencies.cmake)
include(GNUInstallDirs)

# Dependency direction (each module links only to those on its left):
#   core <- optics <- detector <- sim ;  core <- analysis <- sim
add_subdirectory(core)
add_subdirectory(optics)
add_subdirectory(detector)
add_subdirectory(analysis)
add_subdirectory(sim)
# The Python module binds everything below it (python -> sim). A sanitizer
# build leaves it out: Python would have to preload the sanitizer runtime.
if(STARSIM_BUILD_PYTHON AND NOT STARSIM_SANITIZE)
  add_subdirectory(python)
endif()

if(STARSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STARSIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(cmake/StarsimInstall.cmake)
