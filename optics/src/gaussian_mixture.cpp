// GaussianMixturePsf (parameter table in gaussian_mixture.h).
#include "starsim/optics/gaussian_mixture.h"

#include <algorithm>
#include <cmath>

#include "starsim/core/error.h"

namespace starsim::optics {

GaussianMixturePsf::GaussianMixturePsf(std::vector<GaussianComponent> components, QuadratureParams q)
    : Psf(q), c_(std::move(components)) {
  quad_.validate();
  require(!c_.empty(), "weight", "a Gaussian mixture needs at least one component");
  double total = 0;
  for (const GaussianComponent& c : c_) {
    require(std::isfinite(c.weight) && c.weight >= 0, "weight", "must be a non-negative number");
    require(std::isfinite(c.offset_x_px), "offset_x_px", "must be finite");
    require(std::isfinite(c.offset_y_px), "offset_y_px", "must be finite");
    total += c.weight;
  }
  require(total > 0, "weight", "at least one component needs a positive weight");
  for (GaussianComponent& c : c_) {
    c.weight /= total;
    g_.emplace_back(c.shape, q);
  }
}

double GaussianMixturePsf::centroid_x_px() const {
  double s = 0;
  for (const GaussianComponent& c : c_) s += c.weight * c.offset_x_px;
  return s;
}

double GaussianMixturePsf::centroid_y_px() const {
  double s = 0;
  for (const GaussianComponent& c : c_) s += c.weight * c.offset_y_px;
  return s;
}

double GaussianMixturePsf::density(double dx, double dy) const {
  double s = 0;
  for (std::size_t k = 0; k < c_.size(); ++k)
    s += c_[k].weight * g_[k].density(dx - c_[k].offset_x_px, dy - c_[k].offset_y_px);
  return s;
}

double GaussianMixturePsf::integrate(const Rect& r) const {
  double s = 0;
  for (std::size_t k = 0; k < c_.size(); ++k) {
    const double ox = c_[k].offset_x_px, oy = c_[k].offset_y_px;
    s += c_[k].weight * g_[k].integrate({r.x0 - ox, r.x1 - ox, r.y0 - oy, r.y1 - oy});
  }
  return s;
}

double GaussianMixturePsf::radius(double eps) const {
  // Each component keeps its share of the flux outside below eps.
  double r = 0;
  for (std::size_t k = 0; k < c_.size(); ++k) {
    if (c_[k].weight == 0) continue;
    const double off = std::max(std::abs(c_[k].offset_x_px), std::abs(c_[k].offset_y_px));
    r = std::max(r, off + g_[k].radius(eps));
  }
  return r;
}

void GaussianMixturePsf::integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0,
                                        int w, int h, double* out) const {
  const std::size_t n = std::size_t(std::max(w, 0)) * std::size_t(std::max(h, 0));
  std::fill(out, out + n, 0.0);
  std::vector<double> tmp(n);
  for (std::size_t k = 0; k < c_.size(); ++k) {
    if (c_[k].weight == 0) continue;
    g_[k].integrate_grid(cx + c_[k].offset_x_px, cy + c_[k].offset_y_px, ap, x0, y0, w, h, tmp.data());
    for (std::size_t i = 0; i < n; ++i) out[i] += c_[k].weight * tmp[i];
  }
}

}  // namespace starsim::optics
