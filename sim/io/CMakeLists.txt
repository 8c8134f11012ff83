# io: frame files (EXR/PNG/TIFF via OpenImageIO, FITS via CFITSIO), truth
# tables, CSV reading, atomic output. Depends on core only.
starsim_add_module(io
  SOURCES src/common.cpp src/output_dir.cpp src/oiio_formats.cpp src/fits.cpp
          src/frames.cpp src/csv.cpp src/truth.cpp
  PUBLIC_DEPS starsim::core
  PRIVATE_DEPS OpenImageIO::OpenImageIO PkgConfig::CFITSIO nlohmann_json::nlohmann_json)
target_compile_definitions(starsim_io PRIVATE STARSIM_VERSION="${PROJECT_VERSION}")
