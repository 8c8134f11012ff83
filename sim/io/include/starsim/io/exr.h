#pragma once
// OpenEXR frames (written and read through OpenImageIO).
// Layout: float32 channel "Y" holds the frame in meta.bunit (DN for ADC
// output; "Y" so that any EXR viewer shows it as a grey image), plus one
// float32 channel per extra plane (e.g. "electrons"). Lossless compression
// (PIZ for one channel, ZIP for several), so values round-trip bit-exactly. The image origin (ROI
// position) is the EXR data-window origin. Metadata: string attributes
// "starsim:*" (see frame.h), numbers in shortest round-trip decimal form.
#include <filesystem>
#include <span>

#include "starsim/io/frame.h"

namespace starsim::io {

inline constexpr const char* kExrMainChannel = "Y";

// Atomic write. Extra channels must match the image's size and have unique
// names other than "Y" (std::invalid_argument otherwise).
void write_exr(const std::filesystem::path& path, const ImageF& image, const FrameMeta& meta,
               std::span<const Channel> extra = {});

// Main image = channel "Y" (or the only channel); every other channel goes to
// FrameFile::channels. InputError if missing, corrupt or not a mono frame.
FrameFile read_exr(const std::filesystem::path& path);

}  // namespace starsim::io
