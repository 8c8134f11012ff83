#pragma once
// Psf: the optical point-spread function of one star image, as a normalised
// surface density on the focal plane in pixel units, centred on the star's
// true position (its light centroid). Immutable once built; models compose
// (defocus and polychromatic PSFs hold other PSFs).
//
// Numerical accuracy (quadrature order) is a separate knob, QuadratureParams,
// never mixed into a model's physics parameters.
#include <memory>

namespace starsim::optics {

// Axis-aligned rectangle in pixels, relative to the PSF centre.
struct Rect {
  double x0, x1, y0, y1;
};

// Photosensitive part of a pixel, relative to the pixel centre, in pixels.
// The full pixel is [-0.5, 0.5] x [-0.5, 0.5].
struct PixelAperture {
  double x_lo = -0.5, x_hi = 0.5, y_lo = -0.5, y_hi = 0.5;
  double area() const { return (x_hi - x_lo) * (y_hi - y_lo); }
};

// Accuracy knob for numerically integrated PSFs: Gauss-Legendre rule with
// `order` nodes per axis on each of `subdivisions` x `subdivisions` sub-cells
// of the integration rectangle.
struct QuadratureParams {
  int order = 8;         // 1..64
  int subdivisions = 2;  // 1..64
  // Throws ParamError("order" | "subdivisions", reason) when out of range.
  void validate() const;
};

// Rectangle covered by the photosensitive area of pixel (i, j) for a star at
// (cx, cy), relative to the star: [i + x_lo - cx, i + x_hi - cx] x [j + y_lo - cy, j + y_hi - cy].
inline Rect pixel_rect(int i, int j, double cx, double cy, const PixelAperture& ap) {
  return {i + ap.x_lo - cx, i + ap.x_hi - cx, j + ap.y_lo - cy, j + ap.y_hi - cy};
}

class Psf {
 public:
  virtual ~Psf() = default;

  // Surface density per unit flux (1/px^2) at offset (dx, dy) px from the centre.
  virtual double density(double dx, double dy) const = 0;

  // Fraction of the flux falling in `r`. The default integrates density()
  // with the model's quadrature; models with closed forms override it.
  virtual double integrate(const Rect& r) const;

  // Half-width (px) of the square around the centre outside which at most
  // `eps` of the flux falls (a window-size hint; models may cap it).
  virtual double radius(double eps) const = 0;

  // Expected flux fraction on the photosensitive area of each pixel of the
  // window [x0, x0+w) x [y0, y0+h) (full-frame pixel indices) for a star at
  // (cx, cy) px; out is row-major, w*h values. Separable models override it.
  virtual void integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0,
                              int w, int h, double* out) const;

  const QuadratureParams& quadrature() const { return quad_; }

 protected:
  explicit Psf(QuadratureParams q = {}) : quad_(q) {}
  QuadratureParams quad_;
};

using PsfPtr = std::shared_ptr<const Psf>;

}  // namespace starsim::optics
