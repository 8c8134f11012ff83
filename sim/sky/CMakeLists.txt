# sky: attitude conventions, star catalogues (the BSC of Debian's xplanet, CSV,
# a synthetic sky) and their projection through the camera, for star maps of
# the real sky.
starsim_add_module(sky SOURCES src/attitude.cpp src/catalogue.cpp src/projection.cpp src/apparent.cpp
  PUBLIC_DEPS starsim::io starsim::optics
  PRIVATE_DEPS Eigen3::Eigen)
