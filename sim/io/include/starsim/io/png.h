#pragma once
// PNG frames, one grey channel holding the raw DN (written with zlib by
// src/png_writer.cpp, read through OpenImageIO):
// 8-bit samples when meta.adc_bits <= 8, 16-bit samples for 9..16 bits.
// Values are NOT rescaled: a 12-bit frame's 4095 is stored as 4095 of 65535,
// so it looks dark in a viewer but reads back exactly. Float frames
// (adc_bits = 0) cannot be stored as PNG (InputError): use EXR or FITS.
// Metadata: the "starsim:*" attributes of frame.h as PNG text chunks.
// The image origin (ROI position) is not stored.
#include <filesystem>

#include "starsim/io/frame.h"

namespace starsim::io {

// Atomic write. InputError unless 1 <= meta.adc_bits <= 16 and every pixel is
// an integer in [0, 2^adc_bits - 1].
void write_png(const std::filesystem::path& path, const ImageF& image, const FrameMeta& meta);

// Raw sample values as float (8/16-bit; grey or grey+alpha, alpha ignored).
FrameFile read_png(const std::filesystem::path& path);

}  // namespace starsim::io
