#pragma once
// GaussianPsf: elliptical 2-D normal distribution.
//
//   parameter     unit  default  meaning
//   sigma_x_px    px    1.0      standard deviation along the ellipse's first axis (> 0)
//   sigma_y_px    px    1.0      standard deviation along the second axis (> 0)
//   angle_deg     deg   0.0      first axis measured from +x towards +y (image rows)
//
// density(u, v) = exp(-u^2/(2 sx^2) - v^2/(2 sy^2)) / (2 pi sx sy), (u, v) the
// offset rotated by -angle. FWHM = 2 sqrt(2 ln 2) sigma.
// Pixel integration: axis-aligned (angle a multiple of 90 deg, or sx == sy):
// exact products of 1-D normal interval probabilities, formed from erfc on
// the same side of 0 so that far-tail pixels keep full relative precision.
// Rotated: exact in x given y (conditional normal, an erf difference) and
// Gauss-Legendre in y with QuadratureParams: `order` nodes on each of
// max(subdivisions, ceil(subdivisions * height / (2 L))) equal pieces of the
// rectangle's height, L = min(marginal sigma_y, sigma(x|y) / |dE[x|y]/dy|)
// (default {8, 2}: one 8-node piece per L).
#include "starsim/optics/psf.h"

namespace starsim::optics {

// FWHM / sigma of a normal distribution, 2 sqrt(2 ln 2).
inline constexpr double kFwhmPerSigma = 2.3548200450309493;

struct GaussianParams {
  double sigma_x_px = 1.0;
  double sigma_y_px = 1.0;
  double angle_deg = 0.0;

  static GaussianParams circular(double sigma_px) { return {sigma_px, sigma_px, 0.0}; }
  static GaussianParams from_fwhm(double fwhm_x_px, double fwhm_y_px, double angle_deg = 0.0) {
    return {fwhm_x_px / kFwhmPerSigma, fwhm_y_px / kFwhmPerSigma, angle_deg};
  }
  static double fwhm_from_sigma(double sigma) { return sigma * kFwhmPerSigma; }
  static double sigma_from_fwhm(double fwhm) { return fwhm / kFwhmPerSigma; }
  // Throws ParamError("sigma_x_px" | "sigma_y_px" | "angle_deg", reason).
  void validate() const;
};

// P(a < X < b) for X ~ N(0, sigma^2), without cancellation in the tails
// (erfc of the argument on the same side of 0).
double normal_interval_probability(double a, double b, double sigma);

class GaussianPsf final : public Psf {
 public:
  explicit GaussianPsf(const GaussianParams& p, QuadratureParams q = {});

  const GaussianParams& params() const { return p_; }
  // True when pixel integration is exact (separable in x and y).
  bool axis_aligned() const { return aligned_; }
  // Marginal standard deviations along image x and y.
  double marginal_sigma_x_px() const { return mx_; }
  double marginal_sigma_y_px() const { return my_; }

  double density(double dx, double dy) const override;
  double integrate(const Rect& r) const override;
  // Union bound: P(|x| > R) + P(|y| > R) <= eps with the larger marginal sigma.
  double radius(double eps) const override;
  void integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w, int h,
                      double* out) const override;

 private:
  int rotated_pieces(double height) const;
  void integrate_grid_rotated(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w, int h,
                              double* out) const;
  GaussianParams p_;
  bool aligned_ = false;
  double ax_ = 0, ay_ = 0;       // axis-aligned case: sigma along image x / y
  double c_ = 1, s_ = 0;         // cos / sin of the angle
  double mx_ = 0, my_ = 0;       // marginal sigmas
  double cond_slope_ = 0;        // E[x | y] = cond_slope_ * y
  double cond_sigma_ = 0;        // sd[x | y]
  double y_scale_ = 1;           // y length over which the rotated integrand varies
  double norm_ = 0;              // 1 / (2 pi sx sy)
};

}  // namespace starsim::optics
