# attitude: the attitude Monte Carlo (`starsim attitude`): star maps ->
# extraction -> identification -> attitude, before and after each
# compensation model fitted on micro-step runs of the same sensor. The default
# is compiled in from scenarios/attitude/seed_sensor_bsc.toml.
set(_mc ${PROJECT_SOURCE_DIR}/scenarios/attitude/seed_sensor_bsc.toml)
file(READ ${_mc} STARSIM_ATTITUDE_SCENARIO)
configure_file(src/default_attitude.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_attitude.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_mc})
starsim_add_module(attitude
  SOURCES src/attitude_mc_scenario.cpp src/attitude_mc.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_attitude.cpp
  PUBLIC_DEPS starsim::starmap starsim::experiments starsim::analysis
  PRIVATE_DEPS Eigen3::Eigen TBB::tbb)
