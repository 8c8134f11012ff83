starsim_add_test(test_io
  SOURCES test_oiio_formats.cpp test_fits.cpp test_tables.cpp test_output_dir.cpp
  LIBS starsim::io OpenImageIO::OpenImageIO PkgConfig::CFITSIO nlohmann_json::nlohmann_json)

# astropy check: a hidden Catch2 case writes FITS files and their expected
# contents (fixture), then /usr/bin/python3 reads them with astropy.
# Exit code 77 (astropy not importable) reports the test as skipped.
add_test(NAME "test_io: astropy fixture: write FITS files"
         COMMAND test_io "[astropy_fixture]")
set_tests_properties("test_io: astropy fixture: write FITS files" PROPERTIES FIXTURES_SETUP io_astropy)
add_test(NAME "test_io: astropy reads starsim FITS with data[y, x] == image(x, y) and the keywords set"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/astropy_reads_fits.py
                 ${PROJECT_BINARY_DIR}/tests/io/astropy)
set_tests_properties("test_io: astropy reads starsim FITS with data[y, x] == image(x, y) and the keywords set"
                     PROPERTIES FIXTURES_REQUIRED io_astropy SKIP_RETURN_CODE 77)
