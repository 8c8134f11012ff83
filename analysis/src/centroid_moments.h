#pragma once
// Internal: shared machinery of the centre-of-gravity family (not installed).
#include <cmath>

#include "starsim/analysis/centroid.h"

namespace starsim::analysis::detail {

// Clips `roi` to the image into c.roi and sets the ROI flags. Returns false
// (c not ok) when nothing is left to measure.
inline bool prepare_roi(const ImageF& img, const Window& roi, Centroid& c) {
  if (roi.empty()) {
    c.flags |= kCentroidEmptyRoi;
    return false;
  }
  const Window r = roi.intersect(img.window());
  if (r.empty()) {
    c.flags |= kCentroidRoiOutside;
    return false;
  }
  if (r != roi) c.flags |= kCentroidRoiClipped;
  c.roi = r;
  return true;
}

// Pointer to the first ROI pixel of full-frame row y.
inline const float* roi_row(const ImageF& img, const Window& r, int y) {
  return img.row(y - img.origin_y()) + (r.x0 - img.origin_x());
}

// Per-pixel weight of a centre-of-gravity estimator.
struct PixelWeight {
  bool used;     // pixel takes part (counts in npix and flux)
  double w;      // weight
  double dw_df;  // derivative of the weight with respect to the pixel value
  double flux;   // contribution to the reported flux
};

// x = sum(w_i x_i) / sum(w_i) with first-order uncertainty
//   var(x) = sum((dw_i/df_i)^2 var_i (x_i - x)^2) / (sum w_i)^2.
// Sums are taken relative to the ROI centre for accuracy.
template <class WeightFn>
Centroid weighted_centroid(const ImageF& img, const Window& roi, const NoiseModel& noise,
                           WeightFn&& weight) {
  Centroid c;
  if (!prepare_roi(img, roi, c)) return c;
  const Window& r = c.roi;
  const double rx = r.x0 + 0.5 * (r.width - 1), ry = r.y0 + 0.5 * (r.height - 1);
  double s0 = 0, sx = 0, sy = 0, flux = 0;
  double v0 = 0, vx = 0, vy = 0, vxx = 0, vyy = 0;
  int npix = 0;
  bool sat = false;
  for (int y = r.y0; y < r.y1(); ++y) {
    const float* row = roi_row(img, r, y);
    const double dy = y - ry;
    for (int i = 0; i < r.width; ++i) {
      const double f = row[i];
      sat |= noise.saturated(f);
      const PixelWeight pw = weight(f);
      if (!pw.used) continue;
      const double dx = (r.x0 + i) - rx;
      ++npix;
      flux += pw.flux;
      s0 += pw.w;
      sx += pw.w * dx;
      sy += pw.w * dy;
      const double g = pw.dw_df * pw.dw_df * noise.variance_dn2(f);
      v0 += g;
      vx += g * dx;
      vy += g * dy;
      vxx += g * dx * dx;
      vyy += g * dy * dy;
    }
  }
  if (sat) c.flags |= kCentroidSaturated;
  c.npix = npix;
  c.flux = flux;
  if (!(s0 > 0.0)) {
    c.flags |= kCentroidNoSignal;
    return c;
  }
  const double mx = sx / s0, my = sy / s0;
  c.x = rx + mx;
  c.y = ry + my;
  // sum g (x_i - x)^2 = vxx - 2 mx vx + mx^2 v0
  const double varx = (vxx - 2.0 * mx * vx + mx * mx * v0) / (s0 * s0);
  const double vary = (vyy - 2.0 * my * vy + my * my * v0) / (s0 * s0);
  c.sigma_x = std::sqrt(varx > 0.0 ? varx : 0.0);
  c.sigma_y = std::sqrt(vary > 0.0 ? vary : 0.0);
  return c;
}

}  // namespace starsim::analysis::detail
