// The SVG plugin, libstarsim_svg.so: SVG -> PNG with librsvg and cairo
// (svg_raster.h). A plugin, loaded on the first plot (plugins.h), because
// librsvg's 49 shared libraries (cairo, pango, glib, X11, ICU) would
// otherwise be loaded by every starsim process at start.
#include <cairo.h>
#include <librsvg/rsvg.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <string>

#include "plugins.h"
#include "starsim/core/error.h"

namespace starsim::io {

namespace {

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  auto* out = static_cast<std::vector<unsigned char>*>(closure);
  out->insert(out->end(), data, data + length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

std::vector<unsigned char> rasterise(std::string_view svg, double scale) {
  // librsvg and fontconfig initialise global state: one rasterisation at a time.
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  GError* err = nullptr;
  std::unique_ptr<RsvgHandle, decltype(&g_object_unref)> h(
      rsvg_handle_new_from_data(reinterpret_cast<const guint8*>(svg.data()), svg.size(), &err), &g_object_unref);
  if (!h) {
    const std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    throw OutputError("plot: librsvg cannot read the SVG: " + why);
  }
  gdouble w = 0, hgt = 0;
  if (!rsvg_handle_get_intrinsic_size_in_pixels(h.get(), &w, &hgt) || !(w > 0 && hgt > 0))
    throw OutputError("plot: the SVG has no size in pixels");
  const int W = int(std::lround(w * scale)), H = int(std::lround(hgt * scale));
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surf(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H), &cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surf.get()), &cairo_destroy);
  const RsvgRectangle viewport{0, 0, double(W), double(H)};
  if (!rsvg_handle_render_document(h.get(), cr.get(), &viewport, &err)) {
    const std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    throw OutputError("plot: librsvg cannot render the SVG: " + why);
  }
  cairo_surface_flush(surf.get());
  std::vector<unsigned char> png;
  if (cairo_surface_write_to_png_stream(surf.get(), &append, &png) != CAIRO_STATUS_SUCCESS)
    throw OutputError("plot: cairo cannot encode the PNG");
  return png;
}

}  // namespace starsim::io

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

extern "C" __attribute__((visibility("default"))) const starsim::io::svg_plugin::Api* starsim_svg_plugin_api() {
  static const starsim::io::svg_plugin::Api api{starsim::io::svg_plugin::kAbi, STARSIM_VERSION,
                                                &starsim::io::rasterise};
  return &api;
}
