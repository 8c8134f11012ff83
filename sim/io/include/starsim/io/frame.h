#pragma once
// What a frame file holds besides its pixels: the plain metadata written into
// (and read back from) EXR attributes, PNG text chunks and FITS keywords.
//
// | field           | unit   | default | FITS keyword | EXR/PNG attribute         |
// |-----------------|--------|---------|--------------|---------------------------|
// | exposure_s      | s      | absent  | EXPTIME      | starsim:exposure_s        |
// | gain_e_per_dn   | e-/DN  | absent  | GAIN         | starsim:gain_e_per_dn     |
// | read_noise_e    | e-     | absent  | RDNOISE      | starsim:read_noise_e      |
// | saturate_dn     | DN     | absent  | SATURATE     | starsim:saturate_dn       |
// | adc_bits        | bit    | 0       | ADCBITS      | starsim:adc_bits          |
// | bunit           | -      | "adu"   | BUNIT        | starsim:bunit             |
// | seed            | -      | absent  | SEED         | starsim:seed              |
// | frame           | -      | absent  | FRAME        | starsim:frame             |
// | scenario        | TOML   | ""      | HISTORY SCN  | starsim:scenario          |
// | date_utc        | ISO    | none    | DATE         | starsim:date              |
// | extras[k]       | -      | -       | HIERARCH STARSIM k | starsim:extra:k     |
// Every writer also records the pixel convention (PIXCONV / starsim:convention)
// and the program (CREATOR / starsim:creator).
//
// adc_bits selects the stored sample type: 0 means the pixels are not ADC
// output (floats, e.g. noise-free electrons) or, for a frame read from a
// file without that information, unknown; 1..8 store 8-bit integers,
// 9..16 store 16-bit integers. Integer formats hold the raw DN, never rescaled.
// Pixel convention: see kPixelConvention (docs/physics.md section 1).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "starsim/core/image.h"

namespace starsim::io {

// Stated in every file and truth table starsim writes.
inline constexpr const char* kPixelConvention =
    "0-based, pixel centre at integer, x=column, y=row; FITS pixel = x+1";

// A standard FITS keyword written as given (e.g. a WCS: CTYPE1, CRVAL1, ...):
// a number when `text` is empty (an integer card when `integer`, e.g.
// A_ORDER), else the string `text`.
struct FitsKeyword {
  std::string key;  // 1-8 characters A-Z 0-9 - _
  double number = 0.0;
  std::string text;
  std::string comment;
  bool integer = false;  // number is written as an integer (it must be one, |n| < 2^53)
  bool operator==(const FitsKeyword&) const = default;
};

struct FrameMeta {
  std::optional<double> exposure_s;     // exposure time, s
  std::optional<double> gain_e_per_dn;  // conversion gain, e-/DN (FITS GAIN is e-/ADU)
  std::optional<double> read_noise_e;   // read noise, e- rms
  std::optional<double> saturate_dn;    // saturation level, DN
  int adc_bits = 0;                     // 0 = float data (not quantized) / unknown, else 1..16
  std::string bunit = "adu";            // unit of the pixel values ("adu", "electron")
  std::optional<std::uint64_t> seed;    // simulation seed
  std::optional<std::int64_t> frame;    // frame index within the run
  std::string scenario;                 // full scenario TOML text
  std::string date_utc;                 // "YYYY-MM-DDThh:mm:ss"; empty: SOURCE_DATE_EPOCH if set, else no date
  std::map<std::string, std::string> extras;  // free key/value provenance
  std::vector<FitsKeyword> keywords;          // FITS only: standard keywords (WCS), after the others
  bool operator==(const FrameMeta&) const = default;
};

// A named extra image plane (e.g. "electrons": noise-free expected electrons).
struct Channel {
  std::string name;  // EXR channel name, e.g. "electrons"
  ImageF image;      // same size and origin as the main image
  std::string unit;  // e.g. "electron"; stored as attribute starsim:unit:<name>
};

// What a reader returns: the main image (DN), extra planes (EXR only), the
// metadata starsim understands, and every header attribute/keyword as text.
struct FrameFile {
  ImageF image;
  std::vector<Channel> channels;
  FrameMeta meta;
  std::map<std::string, std::string> attributes;

  // The extra channel `name`, or nullptr.
  const Channel* channel(const std::string& name) const {
    for (const auto& c : channels)
      if (c.name == name) return &c;
    return nullptr;
  }
};

}  // namespace starsim::io
