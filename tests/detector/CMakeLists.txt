starsim_add_test(test_detector
  SOURCES test_sampling.cpp test_photon_transfer.cpp test_chain.cpp test_fixed_pattern.cpp
          test_determinism.cpp test_params.cpp
  LIBS starsim::detector TBB::tbb)
