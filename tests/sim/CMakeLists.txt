starsim_add_test(test_sim SOURCES test_scenario.cpp test_render.cpp test_cli.cpp
  LIBS starsim::render starsim::io TBB::tbb)
target_compile_definitions(test_sim PRIVATE STARSIM_CLI="$<TARGET_FILE:starsim_cli>")
add_dependencies(test_sim starsim_cli)
