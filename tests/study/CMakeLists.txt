starsim_add_test(test_study SOURCES test_table.cpp test_sweep.cpp test_regress.cpp test_shard.cpp test_fieldgrid.cpp
  LIBS starsim::study)
target_include_directories(test_study PRIVATE ${PROJECT_SOURCE_DIR}/tests/experiments)
