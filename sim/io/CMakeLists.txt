# io: frame files (EXR/TIFF and PNG reading via OpenImageIO, PNG writing with
# zlib, FITS via CFITSIO), truth
# tables, CSV reading, result tables (JSON/CSV round trips), atomic output,
# SVG -> PNG (librsvg, in a renderer process). Depends on core only.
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

# librsvg (plots: SVG -> PNG) in a renderer process, starsim-svg: its 49
# shared libraries would otherwise load with every process, and GLib aborts
# the process it runs in when it cannot create a thread (under a memory limit).
add_executable(starsim_svg src/svg_renderer.cpp)
target_link_libraries(starsim_svg PRIVATE PkgConfig::RSVG)
target_compile_definitions(starsim_svg PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
set_target_properties(starsim_svg PROPERTIES OUTPUT_NAME starsim-svg)

add_dependencies(starsim_io starsim_oiio starsim_svg)
install(TARGETS starsim_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/starsim)
install(TARGETS starsim_svg RUNTIME DESTINATION ${CMAKE_INSTALL_LIBDIR}/starsim)
file(RELATIVE_PATH _from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_oiio.so)
target_compile_definitions(starsim_io PRIVATE
  STARSIM_OIIO_PLUGIN_BUILD="$<TARGET_FILE:starsim_oiio>"
  STARSIM_OIIO_PLUGIN_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/starsim/libstarsim_oiio.so"
  STARSIM_OIIO_PLUGIN_FROM_BINDIR="${_from_bindir}")
file(RELATIVE_PATH _from_bindir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/starsim/starsim-svg)
target_compile_definitions(starsim_io PRIVATE
  STARSIM_SVG_RENDERER_BUILD="$<TARGET_FILE:starsim_svg>"
  STARSIM_SVG_RENDERER_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/starsim/starsim-svg"
  STARSIM_SVG_RENDERER_FROM_BINDIR="${_from_bindir}")
