starsim_add_test(test_core SOURCES test_image.cpp test_rng.cpp LIBS starsim::core)
