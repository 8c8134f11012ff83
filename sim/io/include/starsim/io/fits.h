#pragma once
// FITS frames, written and read with CFITSIO (not OpenImageIO, whose FITS
// support in Debian's 2.4 shifts and flips rows and ignores BZERO).
//
// Pixel layout: image row 0 is the first FITS row, FITS pixel (x+1, y+1)
// holds image(x, y); nothing is flipped (ds9 shows row 0 at the bottom).
// astropy: data[y, x] == image(x, y).
// Sample type from meta.adc_bits:
//   0      -> BITPIX = -32 (float32), e.g. noise-free electrons
//   1..8   -> BITPIX = 8   (unsigned bytes)
//   9..16  -> BITPIX = 16 with BZERO = 32768, BSCALE = 1 (unsigned 16 bit)
// Keywords: EXPTIME [s], GAIN [e-/ADU], RDNOISE [e-], SATURATE [ADU] (each
// when set), BUNIT, ADCBITS, SEED, FRAME, DATE (UTC), CREATOR, PIXCONV (the
// pixel convention), XORIGIN/YORIGIN (0-based ROI origin, when non-zero),
// extras as "HIERARCH STARSIM <KEY> = 'value'" (CFITSIO upper-cases the key;
// the reader returns it lower-case, so lower-case keys round-trip). The scenario TOML is stored
// line by line as HISTORY cards "SCN <text>", a long line continuing on
// cards "SCN+<text>"; '%' and bytes outside printable ASCII are written as
// %XX (hex), as is a space ending a card.
// CFITSIO is built reentrant on Debian: different files may be written from
// different threads at once.
#include <filesystem>
#include <string>
#include <vector>

#include "starsim/io/frame.h"
#include "starsim/io/table.h"

namespace starsim::io {

// Atomic write. InputError if adc_bits > 0 and a pixel is not an integer in
// [0, 2^adc_bits - 1], or adc_bits is outside 0..16.
void write_fits(const std::filesystem::path& path, const ImageF& image, const FrameMeta& meta);

// Float planes of one size as a cube (NAXIS3 = planes.size(), BITPIX -32;
// one plane: a 2-D image), same keywords as write_fits (meta.adc_bits must be 0).
// meta.keywords may name the planes (e.g. PLANE1 = 'before').
void write_fits_planes(const std::filesystem::path& path, const std::vector<ImageF>& planes, const FrameMeta& meta);

// Reads the first image HDU with data (primary, or an extension such as a
// tile-compressed image) as float, BZERO/BSCALE applied. A 3-D cube with one
// plane is accepted. meta from the keywords above (EXPOSURE is accepted for
// EXPTIME); attributes holds every keyword's value as text.
FrameFile read_fits(const std::filesystem::path& path);

// A result table as a FITS binary table (an empty primary HDU, then one
// BINTABLE extension named table.name()): text columns as nA (n = the longest
// value, at least 1), integers as K (64 bit), reals as D (NaN stays NaN);
// TUNITn from each column's unit. `keywords` go into the extension's header
// (e.g. the frame the sources came from), after CREATOR and PIXCONV. No date
// is written, so the bytes depend on the table only. Atomic write.
void write_fits_table(const std::filesystem::path& path, const Table& table,
                      const std::vector<FitsKeyword>& keywords = {});

// Scenario text <-> HISTORY card texts (exposed for tests).
std::vector<std::string> encode_scenario_cards(const std::string& scenario);
std::string decode_scenario_cards(const std::vector<std::string>& cards);

}  // namespace starsim::io
