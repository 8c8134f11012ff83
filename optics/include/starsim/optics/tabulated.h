#pragma once
// TabulatedPsf: a PSF given as an image of samples (measured or ray-traced),
// already in memory (the sim/io layer reads EXR/FITS files; optics does no I/O).
//
//   parameter   unit            default  meaning
//   table       1 (any scale)   -        ImageD of non-negative samples, not all zero;
//                                        its origin_x/origin_y are ignored
//   sample_px   px per sample   0.25     detector pixels per table sample (> 0)
//
// The samples are rescaled so that the surface density integrates to 1 and
// placed so that their light centroid sits at the origin: sample (i, j) is at
// ((i - ci) s, (j - cj) s) px, with (ci, cj) the flux-weighted mean index and s = sample_px.
// density(): bilinear interpolation (zero beyond one sample outside the table).
// Because the bilinear tent basis is symmetric with area s^2, the interpolant
// has exactly unit flux and its centroid exactly at the origin.
// Pixel integration: exact for the interpolant (it is a sum of separable
// tents, so integral = sum_ij v_ij A_i B_j with closed-form 1-D tent
// integrals); this is what any quadrature of density() converges to, so no
// quadrature knob is needed.
// radius(eps): from the samples (a sample counts as outside when its tent
// reaches beyond the square).
#include <vector>

#include "starsim/core/image.h"
#include "starsim/optics/psf.h"

namespace starsim::optics {

struct TabulatedParams {
  double sample_px = 0.25;
  // Throws ParamError("sample_px", reason).
  void validate() const;
};

class TabulatedPsf final : public Psf {
 public:
  // Throws ParamError("table", reason) for an empty, non-finite, negative or all-zero table.
  TabulatedPsf(const ImageD& table, const TabulatedParams& p);

  const TabulatedParams& params() const { return p_; }
  // Light centroid of the input table in sample indices (where the origin was put).
  double centroid_index_x() const { return ci_; }
  double centroid_index_y() const { return cj_; }

  double density(double dx, double dy) const override;
  double integrate(const Rect& r) const override;
  double radius(double eps) const override;
  void integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w, int h,
                      double* out) const override;

 private:
  struct Weights {  // non-zero 1-D tent integrals over an interval
    int first = 0;
    std::vector<double> w;
  };
  Weights axis_weights(double lo, double hi, double c, int n) const;
  double combine(const Weights& wx, const Weights& wy) const;

  TabulatedParams p_;
  int nx_ = 0, ny_ = 0;
  std::vector<double> v_;  // density values (1/px^2), row-major
  double ci_ = 0, cj_ = 0;
};

}  // namespace starsim::optics
