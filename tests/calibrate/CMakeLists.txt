starsim_add_test(test_calibrate SOURCES test_calibrate.cpp LIBS starsim::calibrate TBB::tbb)
