// Plugin search paths (plugins.h) and the SVG plugin's front end (svg_raster.h).
#include "plugins.h"

#include <atomic>
#include <cstdlib>
#include <mutex>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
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

// Address space librsvg, pango and fontconfig take for the first plot beyond
// what the run already holds (their libraries, font caches and pango's
// threads: up to 215 MB measured on Debian 12; runs with 178 MB free still
// crashed inside fontconfig now and then). Later plots reuse them.
constexpr double kFirstPlotBytes = 240.0 * (1 << 20);

std::vector<unsigned char> svg_to_png(std::string_view svg, double scale) {
  static std::atomic<bool> rendered{false};
  if (!rendered) {
    if (const std::string m = memory_excess(kFirstPlotBytes, "rendering PNG plots (librsvg, fontconfig)", 1.0);
        !m.empty())
      throw OutputError("plots: " + m + ": raise the limit");
  }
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
  std::vector<unsigned char> png = api->svg_to_png(svg, scale);
  rendered = true;
  return png;
}

}  // namespace starsim::io
