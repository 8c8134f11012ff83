// The EXR writer and the OpenImageIO readers through the plugin
// (oiio_plugin.h, plugins.h), loaded on first use.
#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "common.h"
#include "oiio_plugin.h"
#include "plugins.h"
#include "starsim/core/error.h"
#include "starsim/io/exr.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/png.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace fs = std::filesystem;

namespace starsim::io {
namespace {

const oiio_plugin::Api& api() {
  static const oiio_plugin::Api* loaded = nullptr;
  static std::string why;
  static std::once_flag once;
  std::call_once(once, [] {
    loaded = load_plugin<oiio_plugin::Api>({"STARSIM_OIIO_PLUGIN", STARSIM_OIIO_PLUGIN_FROM_BINDIR,
                                            STARSIM_OIIO_PLUGIN_BUILD, STARSIM_OIIO_PLUGIN_INSTALL},
                                           "starsim_oiio_plugin_api", oiio_plugin::kAbi, why);
  });
  if (!loaded)
    throw OutputError("EXR and TIFF frames and PNG reading need starsim's OpenImageIO plugin libstarsim_oiio.so, "
                      "which could not be loaded (" + why + "): reinstall starsim, or set STARSIM_OIIO_PLUGIN to its path");
  return *loaded;
}

}  // namespace

bool preload_image_plugin() noexcept {
  try {
    (void)api();
    return true;
  } catch (...) {
    return false;
  }
}

void write_exr(const fs::path& path, const ImageF& image, const FrameMeta& meta, std::span<const Channel> extra) {
  const auto bytes = api().encode_exr(path, image, meta, extra);
  write_bytes_atomic(path, bytes);
}


FrameFile read_with_oiio(const fs::path& path) { return api().read(path, nullptr, nullptr); }
FrameFile read_exr(const fs::path& path) { return api().read(path, "openexr", "an EXR"); }
FrameFile read_png(const fs::path& path) {
  detail::check_png_structure(path);  // damage refused here, before libpng prints its own line
  return api().read(path, "png", "a PNG");
}

}  // namespace starsim::io
