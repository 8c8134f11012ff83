starsim_add_test(test_sky SOURCES test_attitude.cpp test_catalogue.cpp LIBS starsim::sky)
