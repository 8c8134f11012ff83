# pystarsim: the Python module over the C++ core (pybind11), for Debian's
# /usr/bin/python3. The import name is not "starsim": that name on the Python
# package index is an unrelated epidemiology package.
#
# The build tree is importable as it is: build/python holds the package
# (pystarsim/*.py, *.pyi copied from here) and the extension pystarsim/_core*.so.
# `cmake --install` puts the same package under STARSIM_PYTHON_INSTALL_DIR
# (default PREFIX/lib/python3.X/dist-packages: for the prefix /usr/local, on
# the sys.path of Debian's python3).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)  # not a python3 found first on PATH
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "The Python module needs python3-dev and pybind11-dev (apt-get install python3-dev "
                      "pybind11-dev python3-numpy); or configure with -DSTARSIM_BUILD_PYTHON=OFF to leave it out")
endif()

pybind11_add_module(pystarsim_core MODULE
  src/module.cpp src/convert.cpp src/bind_scenario.cpp src/bind_optics.cpp src/bind_render.cpp
  src/bind_analysis.cpp src/bind_experiments.cpp src/bind_bench.cpp)
set_target_properties(pystarsim_core PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/pystarsim)
target_compile_definitions(pystarsim_core PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
target_link_libraries(pystarsim_core PRIVATE starsim::render starsim::starmap starsim::attitude starsim::calibrate
  starsim::experiments starsim::study TBB::tbb)

# The pure-Python part of the package, next to the extension.
set(_py_files __init__.py __init__.pyi _core.pyi py.typed)
foreach(_f ${_py_files})
  configure_file(pystarsim/${_f} ${CMAKE_CURRENT_BINARY_DIR}/pystarsim/${_f} COPYONLY)
endforeach()
set(STARSIM_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR} PARENT_SCOPE)

set(STARSIM_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "Where cmake --install puts the pystarsim package (relative to the prefix, or absolute)")
install(TARGETS pystarsim_core LIBRARY DESTINATION ${STARSIM_PYTHON_INSTALL_DIR}/pystarsim COMPONENT python)
foreach(_f ${_py_files})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pystarsim/${_f} DESTINATION ${STARSIM_PYTHON_INSTALL_DIR}/pystarsim
          COMPONENT python)
endforeach()
