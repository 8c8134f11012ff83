starsim_add_test(test_experiments SOURCES test_microstep.cpp test_report.cpp
  LIBS starsim::experiments)
