// Plugin search paths (plugins.h) and the SVG plugin's front end (svg_raster.h).
#include "plugins.h"

#include <cstdlib>
#include <mutex>

#include "starsim/core/error.h"
#include "starsim/io/svg_raster.h"

namespace fs = std::filesystem;

namespace starsim::io {

std::vector<fs::path> plugin_candidates(const PluginPaths& p) {
  std::vector<fs::path> c;
  if (const char* env = std::getenv(p.env); env && *env) c.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && p.from_bindir) c.push_back(exe.parent_path() / p.from_bindir);
  if (p.build) c.emplace_back(p.build);
  if (p.install) c.emplace_back(p.install);
  return c;
}

std::vector<unsigned char> svg_to_png(std::string_view svg, double scale) {
  static const svg_plugin::Api* api = nullptr;
  static std::string why;
  static std::once_flag once;
  std::call_once(once, [] {
    api = load_plugin<svg_plugin::Api>({"STARSIM_SVG_PLUGIN", STARSIM_SVG_PLUGIN_FROM_BINDIR,
                                        STARSIM_SVG_PLUGIN_BUILD, STARSIM_SVG_PLUGIN_INSTALL},
                                       "starsim_svg_plugin_api", svg_plugin::kAbi, why);
  });
  if (!api)
    throw OutputError("PNG plots need starsim's SVG plugin libstarsim_svg.so, which could not be loaded (" + why +
                      "): reinstall starsim, or set STARSIM_SVG_PLUGIN to its path");
  return api->svg_to_png(svg, scale);
}

}  // namespace starsim::io
