starsim_add_test(test_sky SOURCES test_attitude.cpp test_catalogue.cpp test_apparent.cpp LIBS starsim::sky)
