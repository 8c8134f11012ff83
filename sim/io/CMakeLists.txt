# io: frame files (EXR/PNG/TIFF via OpenImageIO, FITS via CFITSIO), truth
# tables, CSV reading, atomic output, SVG -> PNG (librsvg). Depends on core only.
starsim_add_module(io
  SOURCES src/common.cpp src/output_dir.cpp src/oiio_formats.cpp src/fits.cpp
          src/frames.cpp src/csv.cpp src/truth.cpp src/svg_raster.cpp
  PUBLIC_DEPS starsim::core
  PRIVATE_DEPS OpenImageIO::OpenImageIO PkgConfig::CFITSIO PkgConfig::RSVG nlohmann_json::nlohmann_json)
target_compile_definitions(starsim_io PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
