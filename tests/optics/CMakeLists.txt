starsim_add_test(test_optics
  SOURCES
    test_quadrature.cpp test_gaussian.cpp test_airy.cpp test_defocus.cpp test_polychromatic.cpp
    test_tabulated.cpp test_field.cpp test_field_stretch.cpp test_camera.cpp test_photometry.cpp
  LIBS starsim::optics)
