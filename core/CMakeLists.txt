starsim_add_module(core SOURCES src/image.cpp src/limits.cpp)
target_include_directories(starsim_core SYSTEM PUBLIC $<BUILD_INTERFACE:${RANDOM123_INCLUDE_DIR}>)
