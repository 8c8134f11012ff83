// Photometry (parameter table and equations in photometry.h).
#include "starsim/optics/photometry.h"

#include <cmath>
#include <numbers>

#include "starsim/core/error.h"

namespace starsim::optics {

void PhotometryParams::validate() const {
  require(std::isfinite(zero_point_photons_per_s_m2) && zero_point_photons_per_s_m2 > 0,
          "zero_point_photons_per_s_m2", "must be positive");
  require(std::isfinite(aperture_m) && aperture_m > 0, "aperture_m", "must be a positive length");
  require(std::isfinite(transmission) && transmission > 0 && transmission <= 1, "transmission",
          "must be in (0, 1]");
  require(std::isfinite(qe) && qe > 0 && qe <= 1, "qe", "must be in (0, 1]");
  require(std::isfinite(band_factor) && band_factor > 0, "band_factor", "must be positive");
}

Photometry::Photometry(const PhotometryParams& p) : p_(p) {
  p_.validate();
  photons_per_s_at_m0_ = p_.zero_point_photons_per_s_m2 * (std::numbers::pi * p_.aperture_m * p_.aperture_m / 4.0) *
                         p_.transmission * p_.band_factor;
}

double Photometry::photons(double m, double t) const {
  require(std::isfinite(m), "magnitude", "must be finite");
  require(std::isfinite(t) && t >= 0, "exposure_s", "must be non-negative");
  return photons_per_s_at_m0_ * std::pow(10.0, -0.4 * m) * t;  // Pogson: flux ratio 10^(-0.4 dm)
}

double Photometry::electrons(double m, double t) const { return photons(m, t) * p_.qe; }

double Photometry::magnitude(double electrons, double t) const {
  require(std::isfinite(electrons) && electrons > 0, "electrons", "must be positive");
  require(std::isfinite(t) && t > 0, "exposure_s", "must be positive");
  return -2.5 * std::log10(electrons / (photons_per_s_at_m0_ * p_.qe * t));
}

}  // namespace starsim::optics
