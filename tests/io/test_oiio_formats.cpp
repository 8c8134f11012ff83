// EXR and PNG round trips through OpenImageIO, the generic reader (TIFF) and
// reading frames by extension.
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>

#include "io_test_util.h"
#include "starsim/io/exr.h"
#include "starsim/io/frames.h"
#include "starsim/io/png.h"

using namespace starsim;
using namespace starsim::io;
namespace fs = std::filesystem;
using iotest::bit_identical;
using iotest::input_error;
using Catch::Matchers::Contains;

namespace {

FrameMeta sample_meta(int adc_bits) {
  FrameMeta m;
  m.exposure_s = 0.1;
  m.gain_e_per_dn = 1.0 / 3.0;
  m.read_noise_e = 12.5;
  m.saturate_dn = std::ldexp(1.0, adc_bits > 0 ? adc_bits : 16) - 1;
  m.adc_bits = adc_bits;
  m.bunit = "adu";
  m.seed = 18446744073709551557ULL;  // above 2^63: must survive exactly
  m.frame = 42;
  m.scenario = "# 微步距 scenario\n[detector]\nadc_bits = 8   \n\n[[stars]]\nx = 10.25 # 50% \"quoted\"\n";
  m.date_utc = "2024-05-06T07:08:09";
  m.extras = {{"psf_model", "gaussian"}, {"git", "abc123"}};
  return m;
}

OIIO::TypeDesc stored_type(const fs::path& p) {
  auto in = OIIO::ImageInput::open(p.string());
  REQUIRE(in);
  return in->spec().format;
}

}  // namespace

TEST_CASE("EXR round trip is bit-exact for the DN image, an extra channel, the origin and all metadata") {
  const auto dir = iotest::fresh_dir("exr_round_trip");
  ImageF dn(13, 7, 0.0f, 5, 9);
  ImageF el(13, 7, 0.0f, 5, 9);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 13; ++x) {
      dn(x, y) = float(x) / 3.0f - float(y) * 1e-30f + float(x * y) * 1e20f;
      el(x, y) = std::nextafter(float(x + 100 * y), 1e9f);
    }
  dn(3, 2) = std::numeric_limits<float>::denorm_min();
  dn(4, 2) = -0.0f;
  const FrameMeta meta = sample_meta(0);
  const Channel extra[] = {{"electrons", el, "electron"}};
  write_exr(dir / "f.exr", dn, meta, extra);

  const FrameFile f = read_exr(dir / "f.exr");
  CHECK(bit_identical(f.image, dn));
  REQUIRE(f.channels.size() == 1);
  REQUIRE(f.channel("electrons") != nullptr);
  CHECK(bit_identical(f.channel("electrons")->image, el));
  CHECK(f.channel("electrons")->unit == "electron");
  CHECK(f.meta == meta);
  CHECK(f.attributes.at("starsim:convention") == kPixelConvention);
  CHECK(stored_type(dir / "f.exr") == OIIO::TypeDesc::FLOAT);
}

TEST_CASE("EXR writer rejects an extra channel of the wrong size or a repeated name") {
  const auto dir = iotest::fresh_dir("exr_bad_channel");
  const ImageF dn(4, 3);
  const Channel wrong_size[] = {{"electrons", ImageF(3, 3), ""}};
  CHECK_THROWS_AS(write_exr(dir / "a.exr", dn, FrameMeta{}, wrong_size), std::invalid_argument);
  const Channel repeated[] = {{"Y", ImageF(4, 3), ""}};
  CHECK_THROWS_AS(write_exr(dir / "b.exr", dn, FrameMeta{}, repeated), std::invalid_argument);
  CHECK(fs::is_empty(dir));
}

TEST_CASE("PNG of an 8-bit frame is stored as 8-bit samples and reads back exactly, with metadata") {
  const auto dir = iotest::fresh_dir("png8");
  const ImageF dn = iotest::dn_pattern(17, 9, 255);
  const FrameMeta meta = sample_meta(8);
  write_png(dir / "f.png", dn, meta);
  CHECK(stored_type(dir / "f.png") == OIIO::TypeDesc::UINT8);
  const FrameFile f = read_png(dir / "f.png");
  CHECK(bit_identical(f.image, dn));
  CHECK(f.meta == meta);
}

TEST_CASE("PNG of a 12-bit frame is stored as 16-bit raw DN (not rescaled) and reads back exactly") {
  const auto dir = iotest::fresh_dir("png12");
  const ImageF dn = iotest::dn_pattern(17, 9, 4095);
  FrameMeta meta = sample_meta(12);
  write_png(dir / "f.png", dn, meta);
  CHECK(stored_type(dir / "f.png") == OIIO::TypeDesc::UINT16);
  const FrameFile f = read_png(dir / "f.png");
  CHECK(bit_identical(f.image, dn));
  CHECK(f.image(16, 8) == 4095.0f);  // raw: not scaled to 65535
}

TEST_CASE("PNG of a 16-bit frame keeps 65535") {
  const auto dir = iotest::fresh_dir("png16");
  const ImageF dn = iotest::dn_pattern(8, 5, 65535);
  write_png(dir / "f.png", dn, sample_meta(16));
  const ImageF back = read_frame(dir / "f.png");
  CHECK(bit_identical(back, dn));
  CHECK(back(7, 4) == 65535.0f);
}

TEST_CASE("PNG writer refuses float data and values the ADC cannot produce, naming the file") {
  const auto dir = iotest::fresh_dir("png_refuse");
  ImageF img = iotest::dn_pattern(4, 4, 255);
  CHECK_THAT(input_error([&] { write_png(dir / "float.png", img, sample_meta(0)); }),
             Contains("float.png") && Contains("adc_bits = 0"));
  img(1, 2) = 256.0f;
  CHECK_THAT(input_error([&] { write_png(dir / "over.png", img, sample_meta(8)); }),
             Contains("over.png") && Contains("pixel (1, 2) = 256"));
  img(1, 2) = 7.5f;
  CHECK_THAT(input_error([&] { write_png(dir / "frac.png", img, sample_meta(8)); }), Contains("7.5"));
  img(1, 2) = -1.0f;
  CHECK_THAT(input_error([&] { write_png(dir / "neg.png", img, sample_meta(8)); }), Contains("-1"));
  CHECK(fs::is_empty(dir));
}

TEST_CASE("generic reader returns raw integer values of a 16-bit TIFF and a grey+alpha PNG") {
  const auto dir = iotest::fresh_dir("generic");
  {
    OIIO::ImageSpec spec(5, 3, 1, OIIO::TypeDesc::UINT16);
    spec.attribute("ExposureTime", 0.25f);
    std::vector<std::uint16_t> px(15);
    for (int i = 0; i < 15; ++i) px[std::size_t(i)] = std::uint16_t(1000 * i + 7);
    auto out = OIIO::ImageOutput::create((dir / "cam.tif").string());
    REQUIRE(out);
    REQUIRE(out->open((dir / "cam.tif").string(), spec));
    REQUIRE(out->write_image(OIIO::TypeDesc::UINT16, px.data()));
    out->close();
  }
  const FrameFile t = read_frame_file(dir / "cam.tif");
  REQUIRE(t.image.width() == 5);
  REQUIRE(t.image.height() == 3);
  CHECK(t.image(0, 0) == 7.0f);
  CHECK(t.image(4, 2) == 14007.0f);  // (x=4, y=2) is element 2*5+4 = 14
  REQUIRE(t.meta.exposure_s);
  CHECK(*t.meta.exposure_s == Approx(0.25));
  {
    OIIO::ImageSpec spec(2, 2, 2, OIIO::TypeDesc::UINT8);
    spec.alpha_channel = 1;
    spec.attribute("oiio:UnassociatedAlpha", 1);  // store these samples as they are
    const std::uint8_t px[8] = {10, 255, 20, 255, 30, 0, 40, 255};
    auto out = OIIO::ImageOutput::create((dir / "ga.png").string());
    REQUIRE(out->open((dir / "ga.png").string(), spec));
    REQUIRE(out->write_image(OIIO::TypeDesc::UINT8, px));
    out->close();
  }
  const ImageF g = read_frame(dir / "ga.png");
  CHECK(g(0, 0) == 10.0f);
  CHECK(g(1, 0) == 20.0f);
  CHECK(g(0, 1) == 30.0f);
  CHECK(g(1, 1) == 40.0f);
}

TEST_CASE("generic reader refuses a colour image with a message naming the file") {
  const auto dir = iotest::fresh_dir("colour");
  OIIO::ImageSpec spec(2, 2, 3, OIIO::TypeDesc::UINT8);
  const std::uint8_t px[12] = {};
  auto out = OIIO::ImageOutput::create((dir / "rgb.png").string());
  REQUIRE(out->open((dir / "rgb.png").string(), spec));
  REQUIRE(out->write_image(OIIO::TypeDesc::UINT8, px));
  out->close();
  CHECK_THAT(input_error([&] { read_frame(dir / "rgb.png"); }), Contains("rgb.png") && Contains("3 channels"));
}

TEST_CASE("read_frame dispatches on the extension and reads FITS, PNG and EXR to the same image") {
  const auto dir = iotest::fresh_dir("dispatch");
  const ImageF dn = iotest::dn_pattern(6, 4, 255);
  const FrameMeta meta = sample_meta(8);
  write_frame(dir / "a.fits", dn, meta);
  write_frame(dir / "b.PNG", dn, meta);
  write_frame(dir / "c.exr", dn, meta);
  CHECK(bit_identical(read_frame(dir / "a.fits"), dn));
  CHECK(bit_identical(read_frame(dir / "b.PNG"), dn));
  CHECK(bit_identical(read_frame(dir / "c.exr"), dn));
  CHECK(frame_format("x.fit") == FrameFormat::Fits);
  CHECK(frame_format("x.FTS") == FrameFormat::Fits);
  CHECK(frame_format("x.tiff") == FrameFormat::Tiff);
}

TEST_CASE("every frame writer of the table writes a file its extension reads back bit for bit, only EXR keeps "
          "channels, and an unknown name is refused listing the table") {
  const auto dir = iotest::fresh_dir("writers");
  const ImageF dn = iotest::dn_pattern(6, 4, 255);
  const FrameMeta meta = sample_meta(8);
  const std::vector<Channel> channels{{"electrons", ImageF(6, 4), "electron"}};
  CHECK(frame_writer_names() == "exr, png, fits");
  CHECK(frame_writer_names(",") == "exr,png,fits");
  for (const FrameWriter& w : frame_writers()) {
    INFO(w.name);
    const fs::path p = dir / ("f" + std::string(w.extension));
    REQUIRE(is_frame_file(p));
    write_frame(p, dn, meta, w.extra_channels ? std::span<const Channel>(channels) : std::span<const Channel>());
    CHECK(bit_identical(read_frame(p), dn));
    CHECK(&frame_writer(w.name, "output.formats") == &w);
    CHECK(w.image_plugin == (frame_format(p) == FrameFormat::Exr));
    if (!w.extra_channels) CHECK_THROWS_AS(write_frame(p, dn, meta, channels), std::invalid_argument);
  }
  CHECK_FALSE(find_frame_writer("tiff"));
  CHECK_THAT(input_error([] { frame_writer("jpg", "--frames jpg"); }),
             Contains("--frames jpg: 'jpg' is not one of exr, png, fits"));
}

TEST_CASE("unknown extension gives an InputError naming the file and the known extensions") {
  CHECK_THAT(input_error([] { read_frame("frames/shot_001.jpg"); }),
             Contains("frames/shot_001.jpg") && Contains(".fits") && Contains(".exr"));
  CHECK_THAT(input_error([] { write_frame("out/x.bmp", ImageF(2, 2), FrameMeta{}); }), Contains("out/x.bmp"));
}

TEST_CASE("missing frame files give an InputError naming the file, for every format") {
  const auto dir = iotest::fresh_dir("missing");
  for (const char* name : {"nope.fits", "nope.png", "nope.exr", "nope.tif"}) {
    const std::string msg = input_error([&] { read_frame(dir / name); });
    CHECK_THAT(msg, Contains(name) && Contains("does not exist"));
    CHECK(msg.find('\n') == std::string::npos);
  }
}

TEST_CASE("corrupt frame files give a one-line InputError naming the file") {
  const auto dir = iotest::fresh_dir("corrupt");
  for (const char* name : {"bad.fits", "bad.png", "bad.exr", "bad.tif"}) {
    std::ofstream(dir / name) << "this is not an image at all, just some text\n";
    const std::string msg = input_error([&] { read_frame(dir / name); });
    CHECK_THAT(msg, Contains(name));
    CHECK(msg.find('\n') == std::string::npos);
  }
}

TEST_CASE("a truncated PNG is an InputError, not a partial image") {
  const auto dir = iotest::fresh_dir("truncated");
  write_png(dir / "full.png", iotest::dn_pattern(64, 64, 255), sample_meta(8));
  const auto size = fs::file_size(dir / "full.png");
  fs::copy_file(dir / "full.png", dir / "cut.png");
  fs::resize_file(dir / "cut.png", size / 2);
  CHECK_THAT(input_error([&] { read_frame(dir / "cut.png"); }), Contains("cut.png"));
}

TEST_CASE("a damaged PNG is refused by its structure with one message, before libpng sees it") {
  const auto dir = iotest::fresh_dir("damaged_png");
  write_png(dir / "good.png", iotest::dn_pattern(24, 20, 255), sample_meta(8));
  std::ifstream in(dir / "good.png", std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK_NOTHROW(read_frame(dir / "good.png"));
  auto refused = [&](const std::string& name, const std::string& bytes, const char* why) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    const std::string msg = input_error([&] { read_frame(dir / name); });
    CHECK_THAT(msg, Contains(name) && Contains("not a valid PNG file") && Contains(why));
    CHECK(msg.find('\n') == std::string::npos);
  };
  // A chunk length of 2 GB after the IHDR (fuzz_frame's png_chunk_length_2gb:
  // it used to be allocated and zero-filled before the read failed).
  std::string huge = good.substr(0, 8 + 25);
  huge += std::string("\x7f\xff\xff\xf0tEXt", 8) + "abcdef";
  refused("huge_chunk.png", huge, "truncated");
  std::string crc = good;
  crc[8 + 25 + 20] ^= 0x40;  // inside the chunk after IHDR
  refused("crc.png", crc, "CRC error");
  refused("nosig.png", "GIF89a" + good.substr(6), "signature");
}

TEST_CASE("list_frames returns frame files in natural order, skipping hidden and other files") {
  const auto dir = iotest::fresh_dir("listing");
  for (const char* n : {"frame_10.fits", "frame_2.fits", "frame_1.png", "frame_002b.exr", ".hidden.fits",
                        "notes.txt", "frame_100.TIF"})
    std::ofstream(dir / n) << "x";
  fs::create_directory(dir / "sub.fits");
  std::vector<std::string> names;
  for (const auto& p : list_frames(dir)) names.push_back(p.filename().string());
  CHECK(names == std::vector<std::string>{"frame_1.png", "frame_2.fits", "frame_002b.exr", "frame_10.fits",
                                          "frame_100.TIF"});
  CHECK_THAT(input_error([&] { list_frames(dir / "absent"); }), Contains("absent"));
}

TEST_CASE("natural order compares digit runs by value") {
  CHECK(natural_less("f2", "f10"));
  CHECK_FALSE(natural_less("f10", "f2"));
  CHECK(natural_less("a", "b"));
  CHECK(natural_less("f1", "f1a"));
  CHECK(natural_less("f1", "f01"));
  CHECK_FALSE(natural_less("f01", "f1"));
  CHECK_FALSE(natural_less("same9", "same9"));
}
