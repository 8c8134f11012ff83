# study: sweeps of error sources over the micro-step experiment (sweep.h),
# their runner with checkpoints (sweep_run.h), result tables (table.h) and
# reporters.
starsim_add_module(study
  SOURCES src/sweep.cpp src/sweep_task.cpp src/sweep_reduce.cpp src/sweep_report.cpp
          src/sweep_run.cpp src/regress.cpp src/regress_stats.cpp src/shard.cpp src/slurm.cpp
  PUBLIC_DEPS starsim::experiments nlohmann_json::nlohmann_json
  PRIVATE_DEPS TBB::tbb)
