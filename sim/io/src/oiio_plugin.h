#pragma once
// The boundary between starsim_io and its OpenImageIO plugin (not installed).
//
// OpenImageIO's Debian build pulls in about 260 shared libraries (OpenCV,
// FFmpeg, ...), whose loading and relocation cost a process about 0.37 s
// before main(). Only EXR/PNG/TIFF frames need them, so OIIO is linked into
// a plugin, libstarsim_oiio.so, that io loads (dlopen) on the first frame it
// encodes or reads; sweeps, merges and regression runs never pay for it.
// The plugin encodes to memory and reads; the atomic file writes stay in io.
#include <filesystem>
#include <span>
#include <vector>

#include "starsim/io/frame.h"

namespace starsim::io::oiio_plugin {

inline constexpr int kAbi = 2;  // 2: PNG is written by io itself (png_writer.cpp)

struct Api {
  int abi;              // kAbi of the plugin's build
  const char* version;  // STARSIM_VERSION of the plugin's build
  // The file's bytes (exceptions as the writers document, naming `path`).
  std::vector<unsigned char> (*encode_exr)(const std::filesystem::path& path, const ImageF& image,
                                           const FrameMeta& meta, std::span<const Channel> extra);
  // expect: the OIIO format the file must have ("openexr", "png"), or nullptr; what: "an EXR".
  FrameFile (*read)(const std::filesystem::path& path, const char* expect, const char* what);
};

}  // namespace starsim::io::oiio_plugin

// The plugin's one exported symbol.
extern "C" const starsim::io::oiio_plugin::Api* starsim_oiio_plugin_api();
