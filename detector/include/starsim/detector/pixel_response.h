#pragma once
// Pixel response: the photosensitive rectangle inside each pixel (fill
// factor and placement) and the photo-response non-uniformity (PRNU,
// EMVA 1288 section 8: relative rms of the pixel gains, a fixed pattern).
// Quantum efficiency is part of the photometry (optics): the detector's input
// is expected photo-electrons.
//
// | key         | unit     | default  | meaning                                       |
// |-------------|----------|----------|-----------------------------------------------|
// | fill_x      | fraction | 1        | sensitive width / pixel pitch, (0, 1]         |
// | fill_y      | fraction | 1        | sensitive height / pixel pitch, (0, 1]        |
// | placement   | name     | "offset" | offset, insensitive_left/right/bottom/top     |
// | offset_x_px | pixel    | 0        | rectangle centre - pixel centre, x (offset)   |
// | offset_y_px | pixel    | 0        | rectangle centre - pixel centre, y (offset)   |
// | prnu_rms    | fraction | 0        | rms of the relative gain, gain_i = 1 + prnu z |
//
// placement: "offset" puts the rectangle's centre at (offset_x_px,
// offset_y_px) from the pixel centre. "insensitive_left" is the seed's pixel:
// an insensitive strip of width 1 - fill_x on the low-x side, so the sensitive
// part is flush with the high-x edge ("insensitive_right" mirrors it;
// "insensitive_bottom"/"insensitive_top" do the same along y, bottom = low y,
// row 0 side). The axis a named placement fixes must have its offset 0; the
// other axis still takes its offset. The rectangle must lie inside the pixel.
#include <cstdint>
#include <string>
#include <string_view>

#include "starsim/optics/psf.h"

namespace starsim::detector {

enum class FillPlacement { Offset, InsensitiveLeft, InsensitiveRight, InsensitiveBottom, InsensitiveTop };

// "offset", "insensitive_left", ...; throws ParamError("placement", ...) for other names.
FillPlacement parse_fill_placement(std::string_view name);
std::string_view to_string(FillPlacement p);

struct PixelResponseParams {
  double fill_x = 1.0;
  double fill_y = 1.0;
  FillPlacement placement = FillPlacement::Offset;
  double offset_x_px = 0.0;
  double offset_y_px = 0.0;
  double prnu_rms = 0.0;  // 0 .. 1
  void validate() const;   // throws ParamError(key, reason)

  // The photosensitive rectangle relative to the pixel centre.
  optics::PixelAperture aperture() const;

  // gain_i = max(0, 1 + prnu_rms * z_i), z_i ~ N(0, 1) from word 0 of
  // CounterRng(seed, Stream::Prnu, 0, pixel) (slow path: its later blocks):
  // identical in every frame. Stored as float (the precision of the maps).
  float prnu_gain(std::uint64_t seed, std::uint64_t pixel) const;
  // gain[i] = prnu_gain(seed, item0 + i) for 0 <= i < n <= 64.
  void prnu_gains(std::uint64_t seed, std::uint64_t item0, int n, float* gain) const;
};

}  // namespace starsim::detector
