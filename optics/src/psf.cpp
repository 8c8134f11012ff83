// Default pixel integration for any Psf: tensor Gauss-Legendre quadrature of
// density() (QuadratureParams: `order` nodes per axis on `subdivisions`^2 cells).
#include "starsim/optics/psf.h"

#include "starsim/core/error.h"
#include "starsim/optics/quadrature.h"

namespace starsim::optics {

void QuadratureParams::validate() const {
  require(order >= 1 && order <= 64, "order", "must be in 1..64");
  require(subdivisions >= 1 && subdivisions <= 64, "subdivisions", "must be in 1..64");
}

double Psf::integrate(const Rect& r) const {
  const GaussLegendreRule& g = gauss_legendre(quad_.order);
  const int m = quad_.subdivisions;
  const double hx = (r.x1 - r.x0) / m, hy = (r.y1 - r.y0) / m;
  double sum = 0.0;
  for (int cy = 0; cy < m; ++cy) {
    const double ymid = r.y0 + (cy + 0.5) * hy;
    for (int cx = 0; cx < m; ++cx) {
      const double xmid = r.x0 + (cx + 0.5) * hx;
      double s = 0.0;
      for (std::size_t j = 0; j < g.nodes.size(); ++j) {
        const double y = ymid + 0.5 * hy * g.nodes[j];
        double sx = 0.0;
        for (std::size_t i = 0; i < g.nodes.size(); ++i)
          sx += g.weights[i] * density(xmid + 0.5 * hx * g.nodes[i], y);
        s += g.weights[j] * sx;
      }
      sum += s;
    }
  }
  return sum * 0.25 * hx * hy;
}

void Psf::integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w,
                         int h, double* out) const {
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      out[std::size_t(j) * std::size_t(w) + std::size_t(i)] =
          integrate(pixel_rect(x0 + i, y0 + j, cx, cy, ap));
}

}  // namespace starsim::optics
