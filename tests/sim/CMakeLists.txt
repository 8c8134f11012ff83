starsim_add_test(test_sim SOURCES test_scenario.cpp test_render.cpp test_cli.cpp
  LIBS starsim::render starsim::io TBB::tbb)
target_compile_definitions(test_sim PRIVATE STARSIM_CLI="$<TARGET_FILE:starsim_cli>")
add_dependencies(test_sim starsim_cli)
starsim_add_test(test_sensor SOURCES test_sensor.cpp
  LIBS starsim::experiments starsim::study starsim::attitude)
starsim_add_test(test_key_reference SOURCES test_key_reference.cpp
  LIBS starsim::experiments starsim::study starsim::attitude starsim::starmap starsim::calibrate)
