add_executable(starsim_cli main.cpp command.cpp terminal.cpp cmd_scenes.cpp cmd_studies.cpp cmd_tools.cpp regress_cmd.cpp scale_out.cpp)
set_target_properties(starsim_cli PROPERTIES OUTPUT_NAME starsim)
target_compile_definitions(starsim_cli PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
target_link_libraries(starsim_cli PRIVATE starsim::render starsim::starmap starsim::attitude starsim::calibrate starsim::experiments starsim::study CLI11::CLI11 TBB::tbb)
