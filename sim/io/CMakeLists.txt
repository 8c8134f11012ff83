# io: frame files (EXR/TIFF and PNG reading via OpenImageIO, PNG writing with
# zlib, FITS via CFITSIO), truth
# tables, CSV reading, result tables (JSON/CSV round trips), atomic output,
# SVG -> PNG (librsvg, in a plugin). Depends on core only.
#
# OpenImageIO lives in a plugin, libstarsim_oiio.so (src/oiio_plugin.h),
# loaded on the first EXR/TIFF frame or PNG read: its ~260 shared libraries would
# otherwise cost every starsim process about 0.37 s at start.
starsim_add_module(io
  SOURCES src/common.cpp src/output_dir.cpp src/oiio_loader.cpp src/png_check.cpp src/fits.cpp
          src/frames.cpp src/csv.cpp src/truth.cpp src/plugins.cpp src/table.cpp src/png_writer.cpp
  PUBLIC_DEPS starsim::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS PkgConfig::CFITSIO ZLIB::ZLIB ${CMAKE_DL_LIBS})
target_compile_definitions(starsim_io PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")

add_library(starsim_oiio MODULE src/oiio_formats.cpp src/common.cpp)
target_include_directories(starsim_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(starsim_oiio PRIVATE starsim::core OpenImageIO::OpenImageIO)
target_compile_definitions(starsim_oiio PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
set_target_properties(starsim_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden PREFIX "lib" OUTPUT_NAME starsim_oiio)

# librsvg (plots: SVG -> PNG) in a second plugin, libstarsim_svg.so: its 49
# shared libraries would otherwise load with every process.
add_library(starsim_svg MODULE src/svg_plugin.cpp)
target_include_directories(starsim_svg PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(starsim_svg PRIVATE starsim::core PkgConfig::RSVG)
target_compile_definitions(starsim_svg PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
set_target_properties(starsim_svg PROPERTIES CXX_VISIBILITY_PRESET hidden PREFIX "lib" OUTPUT_NAME starsim_svg)

add_dependencies(starsim_io starsim_oiio starsim_svg)
install(TARGETS starsim_oiio starsim_svg LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/starsim)
foreach(_p oiio svg)
  string(TOUPPER ${_p} _P)
  file(RELATIVE_PATH _from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_${_p}.so)
  target_compile_definitions(starsim_io PRIVATE
    STARSIM_${_P}_PLUGIN_BUILD="$<TARGET_FILE:starsim_${_p}>"
    STARSIM_${_P}_PLUGIN_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_${_p}.so"
    STARSIM_${_P}_PLUGIN_FROM_BINDIR="${_from_bindir}")
endforeach()
