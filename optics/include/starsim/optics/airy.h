#pragma once
// AiryPsf: Fraunhofer diffraction pattern of a circular aperture with an
// optional central obscuration, normalised to unit flux.
//
//   parameter        unit  default   meaning
//   aperture_m       m     0.03      entrance pupil diameter D (> 0)
//   wavelength_m     m     550e-9    wavelength lambda (> 0)
//   focal_length_m   m     0.03556   focal length f (> 0); N = f / D
//   pixel_pitch_m    m     5.5e-6    detector pixel pitch (> 0)
//   obscuration      1     0         central obscuration ratio eps, 0 <= eps < 1
//
// (Defaults: the seed sensor, 2048 px with 18 deg FOV => f = 6465 px, with the
// 5.5 um pixels of a CMV4000-class 2048 x 2048 detector, and D = 30 mm of
// docs/physics.md section 5.)
//
// With v = pi r / (lambda N) (r in metres = r_px * pixel_pitch_m) and
// k = pi pixel_pitch_m / (lambda N) (v per pixel):
//   p(r) = k^2 / (4 pi (1 - eps^2)) [2 J1(v)/v - eps^2 2 J1(eps v)/(eps v)]^2      (1/px^2)
// (Born & Wolf, Principles of Optics, 7th ed., sec. 8.5.2; obscured: Mahajan,
// JOSA A 3, 470 (1986)), which integrates to 1 over the plane.
// Encircled energy (Mahajan 1986; eps = 0: Rayleigh's formula, Born & Wolf sec. 8.5.2):
//   EE(v) = [1 - J0^2(v) - J1^2(v) + eps^2 (1 - J0^2(eps v) - J1^2(eps v))
//            - 4 eps integral_0^v J1(t) J1(eps t) / t dt] / (1 - eps^2).
// First dark ring (eps = 0) at v = 3.8317, r = 1.21967 lambda N, EE = 0.8378.
//
// radius(eps) cap: the Airy tail density decays like r^-3, so 1 - EE(r) ~
// 2 / (pi v) and a strict eps would need huge windows. radius() returns at
// most max(32 px, 20 first-dark-ring radii); the flux outside the cap is
// 1 - encircled_energy(cap) (7.5e-4 for the defaults).
// Pixel integration: RadialPsf (arc-angle method) with radial_scale_px() =
// dark ring spacing pi / k.
#include "starsim/optics/radial.h"

namespace starsim::optics {

struct AiryParams {
  double aperture_m = 0.03;
  double wavelength_m = 550e-9;
  double focal_length_m = 0.03556;
  double pixel_pitch_m = 5.5e-6;
  double obscuration = 0.0;

  double f_number() const { return focal_length_m / aperture_m; }
  // v per pixel: k = pi pixel_pitch_m / (lambda N).
  double v_per_px() const;
  // Radius of the first dark ring (px), 1.21967 lambda N for eps = 0 (first zero of J1 / pi).
  double first_zero_px() const;
  // Best-fit Gaussian sigma 0.42 lambda N (px), for eps = 0 (Zhang, Zerubia &
  // Olivo-Marin, Appl. Opt. 46, 1819 (2007): paraxial 2-D case 0.21 lambda / NA).
  double gaussian_sigma_px() const;
  // Throws ParamError(field name, reason).
  void validate() const;
};

class AiryPsf final : public RadialPsf {
 public:
  explicit AiryPsf(const AiryParams& p, QuadratureParams q = {});

  const AiryParams& params() const { return p_; }
  double profile(double r_px) const override;
  double encircled_energy(double r_px) const override;
  double radial_scale_px() const override;
  double max_radius_px() const override;

 private:
  AiryParams p_;
  double k_ = 0, eps_ = 0, norm_ = 0;
};

}  // namespace starsim::optics
