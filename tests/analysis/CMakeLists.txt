starsim_add_test(test_analysis
  SOURCES test_centroid.cpp test_centroid_noise.cpp test_centroid_crb.cpp test_segment.cpp test_background_map.cpp test_extract.cpp test_star_id.cpp
  LIBS starsim::analysis)
starsim_add_test(test_compensation
  SOURCES test_compensation.cpp test_compensation_json.cpp test_compensation_field.cpp
  LIBS starsim::analysis)
