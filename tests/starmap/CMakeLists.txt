starsim_add_test(test_starmap SOURCES test_smear.cpp test_frames.cpp LIBS starsim::starmap)
