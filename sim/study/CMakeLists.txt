# study: sweeps of error sources over the micro-step experiment (sweep.h),
# their runner with checkpoints (sweep_run.h), result tables (table.h),
# reporters, and the field grid (fieldgrid.h). The field grid's default is
# compiled in from scenarios/fieldgrid/hu2017.toml.
set(_fov ${PROJECT_SOURCE_DIR}/scenarios/fieldgrid/hu2017.toml)
file(READ ${_fov} STARSIM_FIELDGRID_SCENARIO)
configure_file(src/default_fieldgrid.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_fieldgrid.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_fov})
starsim_add_module(study
  SOURCES src/sweep.cpp src/sweep_task.cpp src/sweep_reduce.cpp src/sweep_report.cpp
          src/sweep_run.cpp src/regress.cpp src/regress_stats.cpp src/shard.cpp src/slurm.cpp
          src/fieldgrid.cpp src/fieldgrid_findings.cpp src/fieldgrid_report.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/default_fieldgrid.cpp
  PUBLIC_DEPS starsim::experiments nlohmann_json::nlohmann_json
  PRIVATE_DEPS TBB::tbb)
