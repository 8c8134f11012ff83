# The embedded default scenario is compiled in from scenarios/default.toml,
# the built-in sensors from scenarios/sensors/.
file(READ ${PROJECT_SOURCE_DIR}/scenarios/default.toml STARSIM_DEFAULT_SCENARIO)
configure_file(src/default_scenario.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp @ONLY)
file(READ ${PROJECT_SOURCE_DIR}/scenarios/sensors/hu2017.toml STARSIM_SENSOR_HU2017)
configure_file(src/builtin_sensors.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_sensors.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/default.toml
             ${PROJECT_SOURCE_DIR}/scenarios/sensors/hu2017.toml)
starsim_add_module(scene
  SOURCES src/param_table.cpp src/overrides.cpp src/scenario.cpp src/sensor.cpp src/build_psf.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_sensors.cpp
  PUBLIC_DEPS starsim::optics starsim::detector tomlplusplus::tomlplusplus
  PRIVATE_DEPS starsim::io)
