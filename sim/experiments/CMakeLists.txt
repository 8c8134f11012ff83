# experiments: the micro-step experiment driver (Hu 2017 section 3), its
# reports and the Table 1 reproduction. The paper scenario is compiled in
# from scenarios/paper/hu2017.toml (as sim/scene embeds scenarios/default.toml).
set(_paper ${PROJECT_SOURCE_DIR}/scenarios/paper/hu2017.toml)
file(READ ${_paper} STARSIM_MICROSTEP_SCENARIO)
configure_file(src/default_microstep.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_microstep.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_paper})
starsim_add_module(experiments
  SOURCES src/microstep_scenario.cpp src/microstep_run.cpp src/study.cpp src/report.cpp
          src/svg_plot.cpp src/compensate_csv.cpp src/extract_run.cpp ${CMAKE_CURRENT_BINARY_DIR}/default_microstep.cpp
  PUBLIC_DEPS starsim::render starsim::analysis starsim::io
  PRIVATE_DEPS TBB::tbb nlohmann_json::nlohmann_json)
