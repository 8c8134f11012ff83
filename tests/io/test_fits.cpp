// FITS through CFITSIO: sample types, BZERO, keywords, row order, scenario.
#include <fitsio.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "io_test_util.h"
#include "starsim/io/fits.h"
#include "starsim/io/frames.h"

using namespace starsim;
using namespace starsim::io;
namespace fs = std::filesystem;
using iotest::bit_identical;
using iotest::input_error;
using Catch::Matchers::Contains;

namespace {

FrameMeta meta_for(int adc_bits) {
  FrameMeta m;
  m.exposure_s = 0.1;
  m.gain_e_per_dn = 2.0 / 3.0;
  m.read_noise_e = 7.25;
  m.saturate_dn = adc_bits ? std::ldexp(1.0, adc_bits) - 1 : 1e5;
  m.adc_bits = adc_bits;
  m.bunit = adc_bits ? "adu" : "electron";
  m.seed = 12345678901234567890ULL;
  m.frame = 3;
  m.scenario = "[camera]\nwidth = 2048\n";
  m.date_utc = "2024-01-02T03:04:05";
  m.extras = {{"psf_model", "Gaussian"}};
  return m;
}

// Raw CFITSIO access for checking what is really in the file.
struct RawFits {
  fitsfile* f = nullptr;
  int status = 0;
  explicit RawFits(const fs::path& p) {
    fits_open_diskfile(&f, p.c_str(), READONLY, &status);
    REQUIRE(status == 0);
  }
  ~RawFits() {
    int s = 0;
    fits_close_file(f, &s);
  }
  int bitpix() {  // as stored
    int b = 0;
    fits_get_img_type(f, &b, &status);
    return b;
  }
  int equivalent_type() {  // after BZERO/BSCALE, e.g. USHORT_IMG
    int b = 0;
    fits_get_img_equivtype(f, &b, &status);
    return b;
  }
  double key_double(const char* k) {
    double v = 0;
    fits_read_key(f, TDOUBLE, k, &v, nullptr, &status);
    REQUIRE(status == 0);
    return v;
  }
  std::string key_string(const char* k) {
    char v[FLEN_VALUE] = {};
    fits_read_key(f, TSTRING, k, v, nullptr, &status);
    REQUIRE(status == 0);
    return v;
  }
  float pixel(long x1, long y1) {  // 1-based FITS pixel
    long fp[2] = {x1, y1};
    float v = 0;
    int anynul = 0;
    fits_read_pix(f, TFLOAT, fp, 1, nullptr, &v, &anynul, &status);
    REQUIRE(status == 0);
    return v;
  }
};

}  // namespace

TEST_CASE("FITS 8-bit frame: BITPIX 8, exact round trip, metadata back") {
  const auto dir = iotest::fresh_dir("fits8");
  const ImageF dn = iotest::dn_pattern(11, 6, 255);
  const FrameMeta meta = meta_for(8);
  write_fits(dir / "f.fits", dn, meta);
  RawFits raw(dir / "f.fits");
  CHECK(raw.bitpix() == BYTE_IMG);
  const FrameFile f = read_fits(dir / "f.fits");
  CHECK(bit_identical(f.image, dn));
  CHECK(f.meta == meta);
}

TEST_CASE("FITS 16-bit frame: BITPIX 16 with BZERO 32768, values above 32767 survive") {
  const auto dir = iotest::fresh_dir("fits16");
  ImageF dn = iotest::dn_pattern(9, 5, 65535);
  dn(1, 0) = 32767.0f;
  dn(2, 0) = 32768.0f;
  dn(3, 0) = 40000.0f;
  dn(4, 0) = 65535.0f;
  const FrameMeta meta = meta_for(16);
  write_fits(dir / "f.fits", dn, meta);
  RawFits raw(dir / "f.fits");
  int stored_bitpix = 0;
  fits_read_key(raw.f, TINT, "BITPIX", &stored_bitpix, nullptr, &raw.status);
  CHECK(stored_bitpix == 16);
  CHECK(raw.equivalent_type() == USHORT_IMG);
  CHECK(raw.key_double("BZERO") == 32768.0);
  CHECK(raw.key_double("BSCALE") == 1.0);
  const FrameFile f = read_fits(dir / "f.fits");
  CHECK(bit_identical(f.image, dn));
  CHECK(f.image(3, 0) == 40000.0f);
  CHECK(f.image(4, 0) == 65535.0f);
  CHECK(f.meta == meta);
}

TEST_CASE("FITS 12-bit frame uses 16-bit storage and refuses DN above 4095") {
  const auto dir = iotest::fresh_dir("fits12");
  ImageF dn = iotest::dn_pattern(9, 5, 4095);
  write_fits(dir / "ok.fits", dn, meta_for(12));
  RawFits raw(dir / "ok.fits");
  CHECK(raw.bitpix() == SHORT_IMG);
  CHECK(raw.equivalent_type() == USHORT_IMG);
  CHECK(bit_identical(read_frame(dir / "ok.fits"), dn));
  dn(2, 3) = 4096.0f;
  CHECK_THAT(input_error([&] { write_fits(dir / "bad.fits", dn, meta_for(12)); }),
             Contains("bad.fits") && Contains("pixel (2, 3) = 4096"));
  CHECK_FALSE(fs::exists(dir / "bad.fits"));
}

TEST_CASE("FITS float image (noise-free electrons): BITPIX -32, bit-exact incl. negatives and NaN") {
  const auto dir = iotest::fresh_dir("fits_float");
  ImageF e(7, 4, 0.0f, 100, 200);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 7; ++x) e(x, y) = float(x) / 7.0f - float(y) * 123.456f + 1e-20f * float(x);
  e(6, 3) = std::nanf("");
  const FrameMeta meta = meta_for(0);
  write_fits(dir / "e.fits", e, meta);
  RawFits raw(dir / "e.fits");
  CHECK(raw.bitpix() == FLOAT_IMG);
  const FrameFile f = read_fits(dir / "e.fits");
  CHECK(bit_identical(f.image, e));  // includes the origin (XORIGIN/YORIGIN)
  CHECK(f.meta == meta);
}

TEST_CASE("FITS header carries the standard keywords with their values and the pixel convention") {
  const auto dir = iotest::fresh_dir("fits_keywords");
  write_fits(dir / "f.fits", iotest::dn_pattern(4, 3, 255), meta_for(8));
  RawFits raw(dir / "f.fits");
  CHECK(raw.key_double("EXPTIME") == 0.1);
  CHECK(raw.key_double("GAIN") == 2.0 / 3.0);  // shortest exact decimal: bit-exact
  CHECK(raw.key_double("RDNOISE") == 7.25);
  CHECK(raw.key_double("SATURATE") == 255.0);
  CHECK(raw.key_double("ADCBITS") == 8.0);
  CHECK(raw.key_string("BUNIT") == "adu");
  CHECK(raw.key_string("DATE") == "2024-01-02T03:04:05");
  CHECK(raw.key_string("PIXCONV") == kPixelConvention);
  CHECK_THAT(raw.key_string("CREATOR"), Contains("starsim"));
  unsigned long long seed = 0;
  fits_read_key(raw.f, TULONGLONG, "SEED", &seed, nullptr, &raw.status);
  CHECK(seed == 12345678901234567890ULL);
  const FrameFile f = read_fits(dir / "f.fits");
  CHECK(f.attributes.at("BUNIT") == "adu");
  CHECK(f.meta.extras.at("psf_model") == "Gaussian");
}

TEST_CASE("FITS writer without a date writes no clock time, or SOURCE_DATE_EPOCH when it is set") {
  const auto dir = iotest::fresh_dir("fits_date");
  FrameMeta m = meta_for(8);
  m.date_utc.clear();
  ::unsetenv("SOURCE_DATE_EPOCH");
  write_fits(dir / "a.fits", iotest::dn_pattern(3, 3, 255), m);
  CHECK(read_fits(dir / "a.fits").meta.date_utc.empty());
  write_fits(dir / "b.fits", iotest::dn_pattern(3, 3, 255), m);
  CHECK(iotest::read_bytes(dir / "a.fits") == iotest::read_bytes(dir / "b.fits"));
  ::setenv("SOURCE_DATE_EPOCH", "1500249600", 1);  // 2017-07-17T00:00:00Z
  write_fits(dir / "c.fits", iotest::dn_pattern(3, 3, 255), m);
  ::unsetenv("SOURCE_DATE_EPOCH");
  CHECK(read_fits(dir / "c.fits").meta.date_utc == "2017-07-17T00:00:00");
}

TEST_CASE("starsim writes image row 0 as the first FITS row: FITS pixel (x+1, y+1) = image(x, y)") {
  const auto dir = iotest::fresh_dir("fits_row_order_write");
  const ImageF dn = iotest::dn_pattern(5, 4, 255);
  write_fits(dir / "f.fits", dn, meta_for(8));
  RawFits raw(dir / "f.fits");
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) CHECK(raw.pixel(x + 1, y + 1) == dn(x, y));
}

TEST_CASE("a FITS file whose first row holds a marker is read with the marker at y = 0") {
  const auto dir = iotest::fresh_dir("fits_row_order_read");
  const fs::path p = dir / "marker.fits";
  {
    fitsfile* f = nullptr;
    int status = 0;
    fits_create_diskfile(&f, p.c_str(), &status);
    long naxes[2] = {6, 4};
    fits_create_img(f, SHORT_IMG, 2, naxes, &status);
    std::vector<short> px(24, 0);
    px[0 * 6 + 2] = 999;  // first FITS row (NAXIS2 index 1), FITS column 3
    px[3 * 6 + 5] = 7;    // last row, last column
    fits_write_img(f, TSHORT, 1, 24, px.data(), &status);
    fits_close_file(f, &status);
    REQUIRE(status == 0);
  }
  const ImageF img = read_frame(p);
  CHECK(img(2, 0) == 999.0f);
  CHECK(img(5, 3) == 7.0f);
  CHECK(img(2, 3) == 0.0f);
  CHECK(img.origin_x() == 0);
}

TEST_CASE("FITS reader finds a tile-compressed image in an extension") {
  const auto dir = iotest::fresh_dir("fits_compressed");
  const fs::path p = dir / "c.fits.fz";
  const ImageF dn = iotest::dn_pattern(32, 16, 4095);
  {
    fitsfile* f = nullptr;
    int status = 0;
    fits_create_diskfile(&f, p.c_str(), &status);
    fits_set_compression_type(f, RICE_1, &status);
    long naxes[2] = {32, 16};
    fits_create_img(f, USHORT_IMG, 2, naxes, &status);
    std::vector<unsigned short> px(dn.data(), dn.data() + dn.size());
    fits_write_img(f, TUSHORT, 1, LONGLONG(px.size()), px.data(), &status);
    fits_close_file(f, &status);
    REQUIRE(status == 0);
  }
  CHECK(bit_identical(read_frame(p), dn));
}

TEST_CASE("scenario TOML survives FITS exactly: UTF-8, '%', tabs, long lines, blank and trailing spaces") {
  const auto dir = iotest::fresh_dir("fits_scenario");
  FrameMeta m = meta_for(8);
  m.scenario = "# 微步距 (micro-step) 65% done\n\n[optics]\n\tsigma_px = 0.5   \nnote = \"" + std::string(190, 'x') +
               " end \"\nlast line without newline ";
  write_fits(dir / "f.fits", iotest::dn_pattern(3, 2, 255), m);
  CHECK(read_fits(dir / "f.fits").meta.scenario == m.scenario);
  m.scenario += "\n";
  write_fits(dir / "g.fits", iotest::dn_pattern(3, 2, 255), m);
  CHECK(read_fits(dir / "g.fits").meta.scenario == m.scenario);
}

TEST_CASE("scenario HISTORY cards fit in 72 columns and never end in a space") {
  const std::string s = std::string(300, 'a') + "%%%" + std::string(140, ' ') + "\n\xE5\xBE\xAE" + std::string(200, '%');
  const auto cards = encode_scenario_cards(s);
  CHECK(cards.size() > 10);
  for (const auto& c : cards) {
    CHECK(c.size() <= 72);
    CHECK(c.back() != ' ');
    for (unsigned char ch : c) CHECK((ch >= 32 && ch <= 126));
  }
  CHECK(decode_scenario_cards(cards) == s);
  CHECK(encode_scenario_cards("").empty());
  CHECK(decode_scenario_cards({}).empty());
}

TEST_CASE("FITS extras too long for one header card are refused, naming the file and key") {
  const auto dir = iotest::fresh_dir("fits_long_extra");
  FrameMeta m = meta_for(8);
  m.extras["note"] = std::string(80, 'n');
  CHECK_THAT(input_error([&] { write_fits(dir / "f.fits", iotest::dn_pattern(3, 2, 255), m); }),
             Contains("f.fits") && Contains("note"));
  CHECK(fs::is_empty(dir));
}

TEST_CASE("FITS reader: missing file, corrupt file and a 3-D cube give InputError naming the file") {
  const auto dir = iotest::fresh_dir("fits_errors");
  CHECK_THAT(input_error([&] { read_fits(dir / "absent.fits"); }), Contains("absent.fits") && Contains("does not exist"));
  std::ofstream(dir / "junk.fits") << std::string(3000, 'j');
  CHECK_THAT(input_error([&] { read_fits(dir / "junk.fits"); }), Contains("junk.fits") && Contains("CFITSIO"));
  {
    fitsfile* f = nullptr;
    int status = 0;
    fits_create_diskfile(&f, (dir / "cube.fits").c_str(), &status);
    long naxes[3] = {4, 3, 2};
    fits_create_img(f, BYTE_IMG, 3, naxes, &status);
    std::vector<unsigned char> px(24, 1);
    fits_write_img(f, TBYTE, 1, 24, px.data(), &status);
    fits_close_file(f, &status);
    REQUIRE(status == 0);
  }
  CHECK_THAT(input_error([&] { read_fits(dir / "cube.fits"); }), Contains("cube.fits") && Contains("2-D"));
}

// Not a ctest case of its own (hidden tag): run by the "astropy" fixture in
// tests/io/CMakeLists.txt, which then checks these files with astropy.
TEST_CASE("astropy fixture: write FITS files and their expected contents", "[.][astropy_fixture]") {
  const fs::path dir = fs::path(STARSIM_BINARY_DIR) / "tests" / "io" / "astropy";
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct Case {
    const char* name;
    int bits;
    int max;
  };
  nlohmann::json expect = nlohmann::json::object();
  for (const Case& c : {Case{"dn8", 8, 255}, Case{"dn16", 16, 65535}, Case{"electrons", 0, 0}}) {
    ImageF img = c.bits ? iotest::dn_pattern(7, 5, c.max) : ImageF(7, 5);
    if (!c.bits)
      for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 7; ++x) img(x, y) = 0.5f * float(x) - 3.0f * float(y) + 0.125f;
    if (c.bits == 16) img(1, 0) = 40000.0f;
    FrameMeta m = meta_for(c.bits);
    m.scenario = "[camera]\nwidth = 7\nheight = 5\n";
    const std::string name = std::string(c.name) + ".fits";
    write_fits(dir / name, img, m);
    // pixels[y * width + x] = image(x, y)
    expect[name] = {{"width", img.width()}, {"height", img.height()},
                    {"bitpix", c.bits == 0 ? -32 : c.bits <= 8 ? 8 : 16},
                    {"exptime", *m.exposure_s}, {"gain", *m.gain_e_per_dn}, {"rdnoise", *m.read_noise_e},
                    {"saturate", *m.saturate_dn}, {"bunit", m.bunit}, {"seed", *m.seed},
                    {"scenario", m.scenario},
                    {"pixels", std::vector<float>(img.data(), img.data() + img.size())}};
  }
  std::ofstream(dir / "expected.json") << expect.dump(1);
  CHECK(fs::exists(dir / "electrons.fits"));
}
