#pragma once
// GaussianMixturePsf: a weighted sum of displaced elliptical Gaussians,
//   p(x, y) = sum_k w_k G_k(x - ox_k, y - oy_k),  weights rescaled to sum 1.
//
//   parameter (per component)  unit  meaning
//   weight                     1     relative flux (>= 0; at least one > 0)
//   offset_x_px, offset_y_px   px    displacement of the component's centre
//   shape                      -     GaussianParams (sigma_x_px, sigma_y_px, angle_deg)
//
// The mixture is not recentred here: its light centroid is sum_k w_k o_k
// (centroid_x_px/centroid_y_px); callers that need the centroid at the origin
// (FieldPsfModel) choose the offsets accordingly.
// Pixel integration: each component's own (exact or semi-analytic) rule.
#include <vector>

#include "starsim/optics/gaussian.h"

namespace starsim::optics {

struct GaussianComponent {
  double weight = 1.0;
  double offset_x_px = 0.0;
  double offset_y_px = 0.0;
  GaussianParams shape{};
};

class GaussianMixturePsf final : public Psf {
 public:
  // Throws ParamError("weight", ...) or the shape's ParamError.
  explicit GaussianMixturePsf(std::vector<GaussianComponent> components, QuadratureParams q = {});

  const std::vector<GaussianComponent>& components() const { return c_; }
  double centroid_x_px() const;
  double centroid_y_px() const;

  double density(double dx, double dy) const override;
  double integrate(const Rect& r) const override;
  double radius(double eps) const override;
  void integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w, int h,
                      double* out) const override;

 private:
  std::vector<GaussianComponent> c_;
  std::vector<GaussianPsf> g_;
};

}  // namespace starsim::optics
