# The embedded default scenario is compiled in from scenarios/default.toml.
file(READ ${PROJECT_SOURCE_DIR}/scenarios/default.toml STARSIM_DEFAULT_SCENARIO)
configure_file(src/default_scenario.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/default.toml)
starsim_add_module(scene
  SOURCES src/param_table.cpp src/overrides.cpp src/scenario.cpp src/build_psf.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp
  PUBLIC_DEPS starsim::optics starsim::detector tomlplusplus::tomlplusplus
  PRIVATE_DEPS starsim::io)
