# io: frame files (EXR/PNG/TIFF via OpenImageIO, FITS via CFITSIO), truth
# tables, CSV reading, result tables (JSON/CSV round trips), atomic output,
# SVG -> PNG (librsvg). Depends on core only.
starsim_add_module(io
  SOURCES src/common.cpp src/output_dir.cpp src/oiio_formats.cpp src/fits.cpp
          src/frames.cpp src/csv.cpp src/truth.cpp src/svg_raster.cpp src/table.cpp
  PUBLIC_DEPS starsim::core nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenImageIO::OpenImageIO PkgConfig::CFITSIO PkgConfig::RSVG)
target_compile_definitions(starsim_io PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
