# starmap: star maps of the real sky (`starsim starmap`): a catalogue at an
# attitude through the camera and detector, motion smear, the FITS WCS, truth,
# quick-looks and region files. The default is compiled in from
# scenarios/starmap/orion.toml.
set(_orion ${PROJECT_SOURCE_DIR}/scenarios/starmap/orion.toml)
file(READ ${_orion} STARSIM_STARMAP_SCENARIO)
configure_file(src/default_starmap.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_starmap.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_orion})
starsim_add_module(starmap
  SOURCES src/smear.cpp src/wcs.cpp src/quicklook.cpp src/starmap.cpp src/starmap_scenario.cpp src/starmap_job.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/default_starmap.cpp
  PUBLIC_DEPS starsim::render starsim::sky
  PRIVATE_DEPS Eigen3::Eigen)
