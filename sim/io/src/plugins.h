#pragma once
// Plugins: parts with large dependency trees, paid for only by the processes
// that need them.
//   libstarsim_oiio.so : OpenImageIO (EXR, TIFF, reading PNG), loaded with
//                        dlopen on first use; exports its Api   oiio_plugin.h
//   starsim-svg        : librsvg + cairo (plots: SVG -> PNG), a process
//                        started on the first plot              svg_protocol.h
// Where a plugin may be, in order: $ENV; the install layout next to the
// executable (BINDIR/../LIBDIR/starsim); this build's tree; the configured
// install prefix. A candidate from another starsim build (ABI or version) is passed over.
#include <dlfcn.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace starsim::io {

struct PluginPaths {
  const char* env;          // environment variable naming the file
  const char* from_bindir;  // relative path from the executable's folder
  const char* build;        // this build's file
  const char* install;      // the installed file
};

std::vector<std::filesystem::path> plugin_candidates(const PluginPaths& p);

// The first candidate that loads and answers `symbol` with an Api of this
// ABI and version; nullptr, with the reasons in `why`, when none does. Never
// unloaded (the libraries keep global state).
template <class Api>
const Api* load_plugin(const PluginPaths& paths, const char* symbol, int abi, std::string& why) {
  for (const auto& p : plugin_candidates(paths)) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(p, ec)) {
      why += (why.empty() ? "" : "; ") + p.string() + ": not there";
      continue;
    }
    void* h = ::dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = ::dlerror();
      why += (why.empty() ? "" : "; ") + std::string(e ? e : p.c_str());
      continue;
    }
    auto* get = reinterpret_cast<const Api* (*)()>(::dlsym(h, symbol));
    const Api* a = get ? get() : nullptr;
    if (a && a->abi == abi && std::string(a->version) == STARSIM_VERSION) return a;
    why += (why.empty() ? "" : "; ") + p.string() + ": from another starsim build";
    ::dlclose(h);
  }
  return nullptr;
}

}  // namespace starsim::io
