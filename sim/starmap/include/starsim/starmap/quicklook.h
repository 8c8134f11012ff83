#pragma once
// A quick look at a raw frame: an 8-bit image a person can see (a raw 12-bit
// frame in a 16-bit PNG looks black), with the truth stars marked, and a ds9
// region file of the same marks.
//
//   parameter          unit  default  meaning
//   black_sigma        1     3        black point: the frame's median + this many noise sigma
//                                     (sigma from the median absolute deviation, 1.4826 MAD)
//   softening_sigma    1     1        asinh softening: linear up to about this many sigma
//   marker_radius_px   px    12       ring radius around each marked star
//
// Stretch (Lupton et al. 2004, PASP 116, 133, Eq. 2, one channel):
//   q = 255 asinh((DN - black) / s) / asinh((white - black) / s), clipped to 0..255,
// s = softening_sigma * sigma, white = the frame's maximum. Marks are grey rings
// (value 160, under brighter pixels) around the marked stars.
#include <string>
#include <vector>

#include "starsim/core/image.h"

namespace starsim::starmap {

struct QuicklookParams {
  double black_sigma = 3.0;
  double softening_sigma = 1.0;
  double marker_radius_px = 12.0;
};

struct Mark {
  double x_px = 0, y_px = 0;  // 0-based pixel
  std::string label;          // e.g. "HR 1790 V=1.64"
};

// 8-bit values (0..255, integers stored as float) for io::write_png with adc_bits = 8.
ImageF quicklook(const ImageF& dn, const std::vector<Mark>& marks, const QuicklookParams& p = {});

// ds9 region file text (image coordinates, FITS pixel = x + 1): one circle per mark.
std::string ds9_regions(const std::vector<Mark>& marks, double radius_px);

}  // namespace starsim::starmap
