# All dependencies come from Debian 12 packages (see scripts/setup-debian.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(OpenImageIO REQUIRED)   # needs openimageio-tools for its config to load
# Debian 12's OpenImageIO config lists /usr/include/opencv4 among its include
# directories although libopenimageio-dev does not depend on libopencv-dev;
# CMake refuses a missing one at generate time. starsim includes no OpenCV
# header, so the paths that do not exist are dropped.
foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(_dirs OpenImageIO::OpenImageIO ${_prop})
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_prop} "${_kept}")
  endif()
endforeach()
find_package(OpenEXR REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(ZLIB REQUIRED)           # PNG writing
find_package(PkgConfig REQUIRED)
pkg_check_modules(CFITSIO REQUIRED IMPORTED_TARGET cfitsio)
pkg_check_modules(RSVG REQUIRED IMPORTED_TARGET librsvg-2.0)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# NLopt (libnlopt-cxx-dev): its C library and the header-only C++ wrapper,
# found directly (Debian ships two NLopt CMake configs with different targets).
find_path(NLOPT_INCLUDE_DIR nlopt.hpp REQUIRED)
find_library(NLOPT_LIBRARY nlopt REQUIRED)
if(STARSIM_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  include(Catch)
endif()

# Adds a starsim library module: starsim_add_module(NAME SOURCES ... DEPS ...)
# Headers live in <module>/include/starsim/<module>/, the target is starsim::<NAME>.
function(starsim_add_module name)
  cmake_parse_arguments(M "" "INCLUDE_DIR" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT M_INCLUDE_DIR)
    set(M_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include)
  endif()
  add_library(starsim_${name} ${M_SOURCES})
  add_library(starsim::${name} ALIAS starsim_${name})
  set_target_properties(starsim_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME starsim_${name})
  target_include_directories(starsim_${name} PUBLIC
    $<BUILD_INTERFACE:${M_INCLUDE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(starsim_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_property(GLOBAL APPEND PROPERTY STARSIM_MODULES starsim_${name})
  set_property(GLOBAL APPEND PROPERTY STARSIM_INCLUDE_DIRS ${M_INCLUDE_DIR})
endfunction()
