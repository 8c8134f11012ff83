// Parameter validation names the offending key; the fill-factor rectangle
// becomes the optics' PixelAperture.
#include <catch2/catch.hpp>

#include <functional>
#include <string>

#include "starsim/core/error.h"
#include "starsim/detector/detector.h"

using namespace starsim;
using namespace starsim::detector;

namespace {

// The key of the ParamError thrown by Detector(params after `edit`), or "" if none.
std::string rejected_key(const std::function<void(DetectorParams&)>& edit) {
  DetectorParams p;
  edit(p);
  try {
    Detector d(p);
  } catch (const ParamError& e) {
    return e.key();
  }
  return "";
}

}  // namespace

TEST_CASE("Out-of-range parameters throw ParamError naming the key", "[detector][params]") {
  CHECK(rejected_key([](DetectorParams&) {}) == "");
  CHECK(rejected_key([](DetectorParams& p) { p.sensor.width_px = 0; }) == "width_px");
  CHECK(rejected_key([](DetectorParams& p) { p.sensor.height_px = 70000; }) == "height_px");
  CHECK(rejected_key([](DetectorParams& p) { p.response.fill_x = 0.0; }) == "fill_x");
  CHECK(rejected_key([](DetectorParams& p) { p.response.fill_x = 1.01; }) == "fill_x");
  CHECK(rejected_key([](DetectorParams& p) { p.response.fill_y = -0.5; }) == "fill_y");
  CHECK(rejected_key([](DetectorParams& p) {
          p.response.fill_x = 0.5;
          p.response.offset_x_px = 0.3;  // rectangle [0.05, 0.55]: sticks out
        }) == "offset_x_px");
  CHECK(rejected_key([](DetectorParams& p) {
          p.response.fill_x = 0.5;
          p.response.offset_x_px = 0.25;  // flush with the edge: fine
        }) == "");
  CHECK(rejected_key([](DetectorParams& p) {
          p.response.fill_x = 0.8;
          p.response.placement = FillPlacement::InsensitiveLeft;
          p.response.offset_x_px = 0.05;
        }) == "offset_x_px");
  CHECK(rejected_key([](DetectorParams& p) { p.response.prnu_rms = -0.01; }) == "prnu_rms");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.dark_current_e_per_s = -1; }) == "dark_current_e_per_s");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.dsnu_e_per_s = -1; }) == "dsnu_e_per_s");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.hot_pixel_fraction = 1.5; }) == "hot_pixel_fraction");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.hot_pixel_rate_e_per_s = -5; }) == "hot_pixel_rate_e_per_s");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.temperature_K = -3; }) == "temperature_K");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.temperature_K = 1e6; }) == "temperature_K");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.doubling_K = 0; }) == "doubling_K");
  CHECK(rejected_key([](DetectorParams& p) { p.dark.reference_temperature_K = 0; }) == "reference_temperature_K");
  CHECK(rejected_key([](DetectorParams& p) { p.noise.background_e_per_px_s = -1; }) == "background_e_per_px_s");
  CHECK(rejected_key([](DetectorParams& p) { p.noise.read_noise_e = -0.1; }) == "read_noise_e");
  CHECK(rejected_key([](DetectorParams& p) { p.noise.read_noise_e = std::nan(""); }) == "read_noise_e");
  CHECK(rejected_key([](DetectorParams& p) { p.full_well.full_well_e = 0; }) == "full_well_e");
  CHECK(rejected_key([](DetectorParams& p) { p.adc.gain_e_per_dn = 0; }) == "gain_e_per_dn");
  CHECK(rejected_key([](DetectorParams& p) { p.adc.bias_dn = -1; }) == "bias_dn");
  CHECK(rejected_key([](DetectorParams& p) { p.adc.adc_bits = 0; }) == "adc_bits");
  CHECK(rejected_key([](DetectorParams& p) { p.adc.adc_bits = 17; }) == "adc_bits");
  CHECK(rejected_key([](DetectorParams& p) { p.adc.adc_bits = 1; }) == "");
}

TEST_CASE("Placement names parse, and unknown names throw ParamError(placement)", "[detector][params]") {
  for (auto pl : {FillPlacement::Offset, FillPlacement::InsensitiveLeft, FillPlacement::InsensitiveRight,
                  FillPlacement::InsensitiveBottom, FillPlacement::InsensitiveTop})
    CHECK(parse_fill_placement(to_string(pl)) == pl);
  try {
    parse_fill_placement("middle");
    FAIL("no exception");
  } catch (const ParamError& e) {
    CHECK(e.key() == "placement");
  }
}

TEST_CASE("Bad exposure inputs are refused", "[detector][params]") {
  DetectorParams p;
  p.sensor.width_px = 16;
  p.sensor.height_px = 16;
  const Detector det(p);
  try {
    det.expose(ImageD(4, 4, 1.0), -1.0, 1, 0);
    FAIL("no exception");
  } catch (const ParamError& e) {
    CHECK(e.key() == "exposure_s");
  }
  ImageD bad(4, 4, 1.0);
  bad(2, 3) = -1.0;
  CHECK_THROWS_AS(det.expose(bad, 1.0, 1, 0), std::invalid_argument);
  bad(2, 3) = std::nan("");
  CHECK_THROWS_AS(det.expose(bad, 1.0, 1, 0), std::invalid_argument);
  CHECK_THROWS_AS(det.expose(ImageD(4, 4, 1.0, 14, 0), 1.0, 1, 0), std::invalid_argument);  // outside
  CHECK_THROWS_AS(det.fixed_pattern(1, {-1, 0, 4, 4}), std::invalid_argument);
}

TEST_CASE("Fill factor and placement give the photosensitive rectangle", "[detector][params]") {
  PixelResponseParams r;
  auto a = r.aperture();
  CHECK(a.x_lo == -0.5);
  CHECK(a.x_hi == 0.5);
  CHECK(a.area() == 1.0);
  // The seed's pixel: insensitive strip on the left, sensitive part flush right.
  r.fill_x = 0.8;
  r.fill_y = 0.9;
  r.placement = FillPlacement::InsensitiveLeft;
  a = r.aperture();
  CHECK(a.x_lo == Approx(-0.3).margin(1e-15));
  CHECK(a.x_hi == 0.5);
  CHECK(a.y_lo == Approx(-0.45).margin(1e-15));
  CHECK(a.y_hi == Approx(0.45).margin(1e-15));
  CHECK(a.area() == Approx(0.72).epsilon(1e-14));
  r.placement = FillPlacement::InsensitiveTop;
  a = r.aperture();
  CHECK(a.x_lo == Approx(-0.4).margin(1e-15));
  CHECK(a.y_lo == -0.5);
  CHECK(a.y_hi == Approx(0.4).margin(1e-15));
  r.placement = FillPlacement::Offset;
  r.offset_x_px = 0.1;
  r.offset_y_px = -0.05;
  a = r.aperture();
  CHECK(a.x_lo == Approx(-0.3).margin(1e-15));
  CHECK(a.x_hi == Approx(0.5).margin(1e-15));
  CHECK(a.y_lo == Approx(-0.5).margin(1e-15));
  CHECK(a.y_hi == Approx(0.4).margin(1e-15));
  DetectorParams p;
  p.response = r;
  CHECK(Detector(p).aperture().x_hi == a.x_hi);
}
