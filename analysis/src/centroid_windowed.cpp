// Windowed (iterative Gaussian-weighted) centre of gravity, SExtractor XWIN_IMAGE.
//   name            unit  default
//   sigma_px        px    0 (from d50 / 2.355)
//   background_dn   DN    0
//   threshold_dn    DN    -inf
//   noise           -     NoiseModel{}
//   control.convergence_px  px  2e-4
//   control.max_iterations  -   16
#include "starsim/analysis/centroid_windowed.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "centroid_moments.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

void WindowedCogControl::validate() const {
  require(std::isfinite(convergence_px) && convergence_px > 0.0, "convergence_px", "must be > 0");
  require(max_iterations >= 1, "max_iterations", "must be >= 1");
}

void WindowedCogParams::validate() const {
  require(std::isfinite(sigma_px) && sigma_px >= 0.0, "sigma_px", "must be >= 0 (0 = automatic)");
  require(std::isfinite(background_dn), "background_dn", "must be finite");
  require(!std::isnan(threshold_dn) && threshold_dn != std::numeric_limits<double>::infinity(),
          "threshold_dn", "must be a number below +inf (-inf = all pixels)");
  noise.validate();
  control.validate();
}

WindowedCog::WindowedCog(const WindowedCogParams& p) : p_(p) { p_.validate(); }

namespace {

// Half-light radius (px) of I = f - background around (x, y) (ROI-local
// coordinates): the radius at which the flux of the pixels nearer than it
// reaches half the total. Pixels are binned by distance (bins of 0.05 px)
// and the radius is interpolated linearly inside the bin where the
// cumulative flux crosses one half.
double half_light_radius(const ImageF& img, const Window& r, double background, double x, double y,
                         double total) {
  constexpr double kBin = 0.05;
  const double rmax = std::hypot(double(r.width), double(r.height));
  std::vector<double> bins(std::size_t(rmax / kBin) + 2, 0.0);
  for (int j = 0; j < r.height; ++j) {
    const float* row = detail::roi_row(img, r, r.y0 + j);
    const double dy2 = (j - y) * (j - y);
    for (int i = 0; i < r.width; ++i) {
      const double d = std::sqrt((i - x) * (i - x) + dy2);
      bins[std::min(std::size_t(d / kBin), bins.size() - 1)] += double(row[i]) - background;
    }
  }
  const double half = 0.5 * total;
  double cum = 0.0;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    if (bins[k] > 0.0 && cum + bins[k] >= half) return kBin * (double(k) + (half - cum) / bins[k]);
    cum += bins[k];
  }
  return kBin * double(bins.size());
}

}  // namespace

Centroid WindowedCog::compute(const ImageF& img, const Window& roi) const {
  Centroid c;
  if (!detail::prepare_roi(img, roi, c)) return c;
  const Window& r = c.roi;
  const int W = r.width, H = r.height;
  const double B = p_.background_dn, T = p_.threshold_dn;

  // Starting point: barycentre of max(f - B, 0) over f >= T (ROI-local coordinates).
  double s0 = 0, sx = 0, sy = 0, total = 0;
  bool sat = false;
  for (int j = 0; j < H; ++j) {
    const float* row = detail::roi_row(img, r, r.y0 + j);
    for (int i = 0; i < W; ++i) {
      const double f = row[i];
      sat |= p_.noise.saturated(f);
      total += f - B;
      if (f >= T && f > B) {
        s0 += f - B;
        sx += (f - B) * i;
        sy += (f - B) * j;
      }
    }
  }
  if (sat) c.flags |= kCentroidSaturated;
  c.flux = total;
  c.npix = int(r.pixels());
  if (!(s0 > 0.0)) {
    c.flags |= kCentroidNoSignal;
    return c;
  }
  double x = sx / s0, y = sy / s0;

  double s = p_.sigma_px;
  if (s <= 0.0) {
    if (!(total > 0.0)) {
      c.flags |= kCentroidNoSignal;
      return c;
    }
    // SExtractor: s = d50 / sqrt(8 ln 2), d50 = 2 x half-light radius.
    s = 2.0 * half_light_radius(img, r, B, x, y, total) / 2.3548200450309493;
    if (!(s > 0.0)) s = 0.5;
  }
  const double inv2s2 = 0.5 / (s * s);
  std::vector<double> ex(static_cast<std::size_t>(W)), ey(static_cast<std::size_t>(H));
  auto weights = [&](double cx, double cy) {
    for (int i = 0; i < W; ++i) ex[std::size_t(i)] = std::exp(-(i - cx) * (i - cx) * inv2s2);
    for (int j = 0; j < H; ++j) ey[std::size_t(j)] = std::exp(-(j - cy) * (j - cy) * inv2s2);
  };

  const auto& ctl = p_.control;
  bool converged = false;
  for (int it = 1; it <= ctl.max_iterations; ++it) {
    weights(x, y);
    double S = 0, Sx = 0, Sy = 0;
    for (int j = 0; j < H; ++j) {
      const float* row = detail::roi_row(img, r, r.y0 + j);
      double rs = 0, rsx = 0;
      for (int i = 0; i < W; ++i) {
        const double wi = ex[std::size_t(i)] * (double(row[i]) - B);
        rs += wi;
        rsx += wi * (i - x);
      }
      S += ey[std::size_t(j)] * rs;
      Sx += ey[std::size_t(j)] * rsx;
      Sy += ey[std::size_t(j)] * rs * (j - y);
    }
    if (!(S > 0.0)) {
      c.flags |= kCentroidNoSignal;
      return c;
    }
    // SExtractor manual section 10.1.2: x <- x + 2 sum(w I (x_i - x)) / sum(w I).
    const double dx = 2.0 * Sx / S, dy = 2.0 * Sy / S;
    x += dx;
    y += dy;
    c.iterations = it;
    if (!(x >= -0.5 && x <= W - 0.5 && y >= -0.5 && y <= H - 0.5)) {
      c.flags |= kCentroidLeftRoi;
      return c;
    }
    if (dx * dx + dy * dy < ctl.convergence_px * ctl.convergence_px) {
      converged = true;
      break;
    }
  }
  if (!converged) c.flags |= kCentroidNotConverged;

  // Uncertainty at the returned position: cov = A^-1 C A^-T (implicit function theorem).
  weights(x, y);
  double axx = 0, axy = 0, ayy = 0, cxx = 0, cxy = 0, cyy = 0;
  const double inv_s2 = 1.0 / (s * s);
  for (int j = 0; j < H; ++j) {
    const float* row = detail::roi_row(img, r, r.y0 + j);
    const double dy = j - y;
    for (int i = 0; i < W; ++i) {
      const double f = row[i];
      const double dx = i - x;
      const double w = ex[std::size_t(i)] * ey[std::size_t(j)];
      const double wI = w * (f - B);
      axx += wI * (dx * dx * inv_s2 - 1.0);
      axy += wI * dx * dy * inv_s2;
      ayy += wI * (dy * dy * inv_s2 - 1.0);
      const double g = w * w * p_.noise.variance_dn2(f);
      cxx += g * dx * dx;
      cxy += g * dx * dy;
      cyy += g * dy * dy;
    }
  }
  const double det = axx * ayy - axy * axy;
  if (det != 0.0) {
    // A^-1 = [ayy -axy; -axy axx] / det
    const double i00 = ayy / det, i01 = -axy / det, i11 = axx / det;
    const double varx = i00 * i00 * cxx + 2 * i00 * i01 * cxy + i01 * i01 * cyy;
    const double vary = i01 * i01 * cxx + 2 * i01 * i11 * cxy + i11 * i11 * cyy;
    c.sigma_x = std::sqrt(std::max(varx, 0.0));
    c.sigma_y = std::sqrt(std::max(vary, 0.0));
  }
  c.x = r.x0 + x;
  c.y = r.y0 + y;
  return c;
}

}  // namespace starsim::analysis
