// starsim-svg, the SVG renderer: SVG -> PNG with librsvg and cairo, in a
// process of its own that starsim starts on the first plot (svg_raster.h).
// Its own process because librsvg's 49 shared libraries (cairo, pango, glib,
// X11, ICU) would otherwise load with every starsim process, and because
// GLib aborts the process when it cannot create a thread or allocate: here
// that ends the renderer, which starsim reports as one error line, not the run.
//
// Protocol on stdin/stdout (svg_protocol.h): a greeting line, then requests
// (u64 length, f64 scale, SVG bytes) answered by (u8 status, u64 length,
// PNG bytes or the error message), until end of input.
#include <cairo.h>
#include <librsvg/rsvg.h>

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "svg_protocol.h"

namespace starsim::io {

namespace {

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  auto* out = static_cast<std::vector<unsigned char>*>(closure);
  out->insert(out->end(), data, data + length);
  return CAIRO_STATUS_SUCCESS;
}

std::vector<unsigned char> rasterise(std::string_view svg, double scale) {
  GError* err = nullptr;
  std::unique_ptr<RsvgHandle, decltype(&g_object_unref)> h(
      rsvg_handle_new_from_data(reinterpret_cast<const guint8*>(svg.data()), svg.size(), &err), &g_object_unref);
  if (!h) {
    const std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    throw std::runtime_error("plot: librsvg cannot read the SVG: " + why);
  }
  gdouble w = 0, hgt = 0;
  if (!rsvg_handle_get_intrinsic_size_in_pixels(h.get(), &w, &hgt) || !(w > 0 && hgt > 0))
    throw std::runtime_error("plot: the SVG has no size in pixels");
  const int W = int(std::lround(w * scale)), H = int(std::lround(hgt * scale));
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surf(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H), &cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surf.get()), &cairo_destroy);
  const RsvgRectangle viewport{0, 0, double(W), double(H)};
  if (!rsvg_handle_render_document(h.get(), cr.get(), &viewport, &err)) {
    const std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    throw std::runtime_error("plot: librsvg cannot render the SVG: " + why);
  }
  cairo_surface_flush(surf.get());
  std::vector<unsigned char> png;
  if (cairo_surface_write_to_png_stream(surf.get(), &append, &png) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("plot: cairo cannot encode the PNG");
  return png;
}

}  // namespace

}  // namespace starsim::io

namespace {

bool read_all(void* p, std::size_t n) {
  auto* c = static_cast<char*>(p);
  while (n > 0) {
    const ssize_t k = ::read(0, c, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    c += k, n -= std::size_t(k);
  }
  return true;
}

bool write_all(const void* p, std::size_t n) {
  auto* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t k = ::write(1, c, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    c += k, n -= std::size_t(k);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  namespace sp = starsim::io::svg_protocol;
  if (argc != 2 || std::strcmp(argv[1], sp::kServe) != 0) {
    std::fprintf(stderr, "starsim-svg: starsim's SVG renderer, started by starsim for its plots (not a command)\n");
    return 2;
  }
  const std::string hello = sp::greeting();
  if (!write_all(hello.data(), hello.size())) return 1;
  for (;;) {
    std::uint64_t n = 0;
    double scale = 0;
    if (!read_all(&n, sizeof n)) return 0;  // starsim is done
    if (n > sp::kMaxSvgBytes || !read_all(&scale, sizeof scale)) return 1;
    std::string svg(n, '\0');
    if (!read_all(svg.data(), n)) return 1;
    std::uint8_t status = 0;
    std::vector<unsigned char> out;
    try {
      out = starsim::io::rasterise(svg, scale);
    } catch (const std::exception& e) {
      status = 1;
      out.assign(e.what(), e.what() + std::strlen(e.what()));
    }
    const std::uint64_t m = out.size();
    if (!write_all(&status, 1) || !write_all(&m, sizeof m) || !write_all(out.data(), out.size())) return 1;
  }
}
