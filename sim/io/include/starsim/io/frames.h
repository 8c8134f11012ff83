#pragma once
// Reading frames by file type, e.g. real camera frames for analysis, and
// listing a folder of frames. Supported extensions (case-insensitive):
//   .fits .fit .fts .fz -> CFITSIO (fits.h)   .png -> png.h
//   .exr                -> exr.h              .tif .tiff -> OpenImageIO
// Any other extension is an InputError naming the file and the list above.
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "starsim/io/frame.h"

namespace starsim::io {

enum class FrameFormat { Fits, Png, Tiff, Exr };

// Format from the extension; InputError for an unknown extension.
FrameFormat frame_format(const std::filesystem::path& path);
bool is_frame_file(const std::filesystem::path& path);  // known extension?

// Generic OpenImageIO reader (PNG, TIFF, EXR, ...; never FITS, which Debian's
// OIIO 2.4 reads wrongly). Integer samples are returned as their raw values
// (not normalised to [0, 1]); 32-bit integers above 2^24 lose precision in
// float. Main image: channel "Y", or the only channel, or channel 0 of
// grey+alpha; colour images are an InputError. Metadata from "starsim:*"
// attributes; exposure_s falls back to the standard "ExposureTime" tag.
FrameFile read_with_oiio(const std::filesystem::path& path);

// EXR, PNG and TIFF go through an OpenImageIO plugin loaded on first use
// (src/oiio_plugin.h). Loading it now, before a command sizes its work
// against the address-space limit, makes those checks count its libraries;
// false (and nothing thrown) when it cannot be loaded: first use reports why.
bool preload_image_plugin() noexcept;

// Reads any supported frame by extension.
FrameFile read_frame_file(const std::filesystem::path& path);
ImageF read_frame(const std::filesystem::path& path);

// Writes by extension (.exr, .png, .fits/.fit/.fts); extra channels only
// for EXR (std::invalid_argument otherwise). TIFF writing is not offered.
void write_frame(const std::filesystem::path& path, const ImageF& image, const FrameMeta& meta,
                 std::span<const Channel> extra = {});

// The formats starsim writes frames in, declared once: the scenario's
// output.formats, --format, `microstep --frames` and their messages read
// this table, and every writer of frames goes through write_frame.
// | name | extension | writer                       | extra channels | loads OpenImageIO |
// |------|-----------|------------------------------|----------------|-------------------|
// | exr  | .exr      | exr.h, half or float         | yes            | yes               |
// | png  | .png      | png.h, 16-bit grey (zlib)    | no             | no                |
// | fits | .fits     | fits.h, CFITSIO              | no             | no                |
struct FrameWriter {
  std::string_view name, extension;
  bool extra_channels;  // keeps the electrons channel and other planes
  bool image_plugin;    // writing loads the OpenImageIO plugin
};
// In their default order (a scenario's output.formats default).
const std::vector<FrameWriter>& frame_writers();
// The writer of that name; nullptr when there is none.
const FrameWriter* find_frame_writer(std::string_view name);
// The writer of that name; else InputError "<label>: 'v' is not one of exr, png, fits".
const FrameWriter& frame_writer(std::string_view name, const std::string& label);
// "exr, png, fits", for messages and help.
std::string frame_writer_names(std::string_view separator = ", ");

// The frame files (known extension, regular file, not hidden) directly in
// `folder`, in natural order: digit runs compare by value, so frame_2 comes
// before frame_10. InputError if the folder does not exist.
std::vector<std::filesystem::path> list_frames(const std::filesystem::path& folder);

// Natural-order "less" used by list_frames (on file names).
bool natural_less(const std::string& a, const std::string& b);

}  // namespace starsim::io
