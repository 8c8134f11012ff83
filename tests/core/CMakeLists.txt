starsim_add_test(test_core SOURCES test_image.cpp test_rng.cpp test_parallel.cpp LIBS starsim::core)
