starsim_add_module(optics
  SOURCES
    src/psf.cpp src/quadrature.cpp src/radial.cpp src/airy_amplitude.cpp
    src/gaussian.cpp src/gaussian_mixture.cpp src/airy.cpp src/defocus.cpp
    src/polychromatic.cpp src/tabulated.cpp src/field.cpp src/field_stretch.cpp src/camera.cpp src/photometry.cpp
  PUBLIC_DEPS starsim::core)
