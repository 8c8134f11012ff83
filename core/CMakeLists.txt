# core: images, RNG, errors, limits, Monitor, and the experiment form (experiment.h, TBB).
starsim_add_module(core SOURCES src/image.cpp src/limits.cpp src/monitor.cpp src/run_inputs.cpp PUBLIC_DEPS TBB::tbb)
target_include_directories(starsim_core SYSTEM PUBLIC $<BUILD_INTERFACE:${RANDOM123_INCLUDE_DIR}>)
