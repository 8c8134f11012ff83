# io: frame files (EXR/PNG/TIFF via OpenImageIO, FITS via CFITSIO), truth
# tables, CSV reading, result tables (JSON/CSV round trips), atomic output,
# SVG -> PNG (librsvg). Depends on core only.
#
# OpenImageIO lives in a plugin, libstarsim_oiio.so (src/oiio_plugin.h),
# loaded on the first EXR/PNG/TIFF frame: its ~260 shared libraries would
# otherwise cost every starsim process about 0.37 s at start.
starsim_add_module(io
  SOURCES src/common.cpp src/output_dir.cpp src/oiio_loader.cpp src/fits.cpp
          src/frames.cpp src/csv.cpp src/truth.cpp src/svg_raster.cpp src/table.cpp
  PUBLIC_DEPS starsim::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::CFITSIO PkgConfig::RSVG ${CMAKE_DL_LIBS})
target_compile_definitions(starsim_io PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")

add_library(starsim_oiio MODULE src/oiio_formats.cpp src/common.cpp)
target_include_directories(starsim_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(starsim_oiio PRIVATE starsim::core OpenImageIO::OpenImageIO)
target_compile_definitions(starsim_oiio PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
set_target_properties(starsim_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden PREFIX "lib" OUTPUT_NAME starsim_oiio)
add_dependencies(starsim_io starsim_oiio)
install(TARGETS starsim_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/starsim)
file(RELATIVE_PATH _plugin_from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_oiio.so)
target_compile_definitions(starsim_io PRIVATE
  STARSIM_OIIO_PLUGIN_BUILD="$<TARGET_FILE:starsim_oiio>"
  STARSIM_OIIO_PLUGIN_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_oiio.so"
  STARSIM_OIIO_PLUGIN_FROM_BINDIR="${_plugin_from_bindir}")
