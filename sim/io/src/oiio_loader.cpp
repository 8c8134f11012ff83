// EXR/PNG writers and the OpenImageIO readers through the plugin
// (oiio_plugin.h), loaded on first use.
#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "oiio_plugin.h"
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

// Where the plugin may be, in order: $STARSIM_OIIO_PLUGIN; the install layout
// next to the executable (BINDIR/../LIBDIR/starsim); this build's tree; the
// configured install prefix. A candidate from another starsim build (ABI or
// version) is passed over.
std::vector<fs::path> candidates() {
  std::vector<fs::path> c;
  if (const char* env = std::getenv("STARSIM_OIIO_PLUGIN"); env && *env) c.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) c.push_back(exe.parent_path() / STARSIM_OIIO_PLUGIN_FROM_BINDIR);
#ifdef STARSIM_OIIO_PLUGIN_BUILD
  c.emplace_back(STARSIM_OIIO_PLUGIN_BUILD);
#endif
#ifdef STARSIM_OIIO_PLUGIN_INSTALL
  c.emplace_back(STARSIM_OIIO_PLUGIN_INSTALL);
#endif
  return c;
}

const oiio_plugin::Api& api() {
  static const oiio_plugin::Api* loaded = nullptr;
  static std::string why;
  static std::once_flag once;
  std::call_once(once, [] {
    for (const auto& p : candidates()) {
      std::error_code ec;
      if (!fs::is_regular_file(p, ec)) {
        why += (why.empty() ? "" : "; ") + p.string() + ": not there";
        continue;
      }
      void* h = ::dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!h) {
        const char* e = ::dlerror();
        why += (why.empty() ? "" : "; ") + std::string(e ? e : p.c_str());
        continue;
      }
      auto* get = reinterpret_cast<const oiio_plugin::Api* (*)()>(::dlsym(h, "starsim_oiio_plugin_api"));
      const oiio_plugin::Api* a = get ? get() : nullptr;
      if (a && a->abi == oiio_plugin::kAbi && std::string(a->version) == STARSIM_VERSION) {
        loaded = a;  // never closed: OIIO keeps global state
        return;
      }
      why += (why.empty() ? "" : "; ") + p.string() + ": from another starsim build";
      ::dlclose(h);
    }
  });
  if (!loaded)
    throw OutputError("EXR, PNG and TIFF frames need starsim's OpenImageIO plugin libstarsim_oiio.so, which "
                      "could not be loaded (" + why + "): reinstall starsim, or set STARSIM_OIIO_PLUGIN to its path");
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

void write_png(const fs::path& path, const ImageF& image, const FrameMeta& meta) {
  const auto bytes = api().encode_png(path, image, meta);
  write_bytes_atomic(path, bytes);
}

FrameFile read_with_oiio(const fs::path& path) { return api().read(path, nullptr, nullptr); }
FrameFile read_exr(const fs::path& path) { return api().read(path, "openexr", "an EXR"); }
FrameFile read_png(const fs::path& path) { return api().read(path, "png", "a PNG"); }

}  // namespace starsim::io
