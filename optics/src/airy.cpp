// AiryPsf (parameter table and equations in airy.h).
#include "starsim/optics/airy.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "airy_amplitude.h"
#include "starsim/core/error.h"
#include "starsim/optics/quadrature.h"

namespace starsim::optics {
namespace {

constexpr double kFirstZeroJ1 = 3.8317059702075123;  // j_{1,1}

}  // namespace

void AiryParams::validate() const {
  require(std::isfinite(aperture_m) && aperture_m > 0, "aperture_m", "must be a positive length");
  require(std::isfinite(wavelength_m) && wavelength_m > 0, "wavelength_m", "must be a positive length");
  require(std::isfinite(focal_length_m) && focal_length_m > 0, "focal_length_m", "must be a positive length");
  require(std::isfinite(pixel_pitch_m) && pixel_pitch_m > 0, "pixel_pitch_m", "must be a positive length");
  require(std::isfinite(obscuration) && obscuration >= 0 && obscuration < 1, "obscuration",
          "must be in [0, 1)");
}

double AiryParams::v_per_px() const { return std::numbers::pi * pixel_pitch_m / (wavelength_m * f_number()); }
double AiryParams::first_zero_px() const { return kFirstZeroJ1 / v_per_px(); }
double AiryParams::gaussian_sigma_px() const { return 0.42 * wavelength_m * f_number() / pixel_pitch_m; }

AiryPsf::AiryPsf(const AiryParams& p, QuadratureParams q) : RadialPsf(q), p_(p) {
  p_.validate();
  quad_.validate();
  k_ = p_.v_per_px();
  eps_ = p_.obscuration;
  norm_ = k_ * k_ / (4.0 * std::numbers::pi * (1.0 - eps_ * eps_));
}

double AiryPsf::profile(double r) const {
  const double v = k_ * r;
  // Amplitude 2J1(v)/v - eps^2 2J1(eps v)/(eps v) (Mahajan 1986).
  const double a = detail::airy_amplitude(v) - (eps_ > 0 ? eps_ * eps_ * detail::airy_amplitude(eps_ * v) : 0.0);
  return norm_ * a * a;
}

double AiryPsf::encircled_energy(double r) const {
  if (r <= 0) return 0.0;
  const double v = k_ * r;
  auto unobscured = [](double x) {  // 1 - J0^2 - J1^2 (Rayleigh; Born & Wolf sec. 8.5.2)
    const double j0 = detail::bessel_j0(x), j1 = detail::bessel_j1(x);
    return 1.0 - j0 * j0 - j1 * j1;
  };
  if (eps_ == 0.0) return unobscured(v);
  // Cross term integral_0^v J1(t) J1(eps t) / t dt = integral eps t a(t) a(eps t) / 4 dt
  // (a = 2 J1(x)/x), Gauss-Legendre on pieces of about a quarter of the J1 period.
  const int pieces = std::max(1, int(std::ceil(v / (0.5 * std::numbers::pi))));
  const double cross = integrate_gl(
      [&](double t) { return 0.25 * eps_ * t * detail::airy_amplitude(t) * detail::airy_amplitude(eps_ * t); },
      0.0, v, 10, pieces);
  const double e2 = eps_ * eps_;
  return (unobscured(v) + e2 * unobscured(eps_ * v) - 4.0 * eps_ * cross) / (1.0 - e2);
}

double AiryPsf::radial_scale_px() const { return std::numbers::pi / k_; }

double AiryPsf::max_radius_px() const { return std::max(32.0, 20.0 * p_.first_zero_px()); }

}  // namespace starsim::optics
