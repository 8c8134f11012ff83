// FieldPsfModel (parameter table and equations in field.h).
#include "starsim/optics/field.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include "starsim/core/error.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/gaussian_mixture.h"

namespace starsim::optics {

void FieldPsfParams::validate() const {
  require(std::isfinite(base_sigma_px) && base_sigma_px > 0, "base_sigma_px", "must be a positive number");
  require(std::isfinite(curvature_px_per_deg2), "curvature_px_per_deg2", "must be finite");
  require(std::isfinite(astigmatism_px_per_deg2), "astigmatism_px_per_deg2", "must be finite");
  require(std::isfinite(coma_px_per_deg), "coma_px_per_deg", "must be finite");
  require(std::isfinite(coma_fraction) && coma_fraction >= 0 && coma_fraction < 1, "coma_fraction",
          "must be in [0, 1)");
  require(std::isfinite(coma_sigma_factor) && coma_sigma_factor > 0, "coma_sigma_factor",
          "must be a positive number");
}

FieldPsfModel::FieldPsfModel(const FieldPsfParams& p, QuadratureParams q) : p_(p), q_(q) {
  p_.validate();
  q_.validate();
}

FieldPsfShape FieldPsfModel::shape(double fx, double fy) const {
  FieldPsfShape s;
  s.field_height_deg = field_height_deg(fx, fy);
  s.azimuth_rad = field_azimuth_rad(fx, fy);
  const double H = s.field_height_deg, H2 = H * H, s0 = p_.base_sigma_px;
  const double c = p_.curvature_px_per_deg2 * H2, a = p_.astigmatism_px_per_deg2 * H2;
  s.sigma_tangential_px = std::sqrt(s0 * s0 + c * c);
  s.sigma_radial_px = std::sqrt(s0 * s0 + c * c + a * a);
  s.coma_separation_px = p_.coma_px_per_deg * H;
  s.coma_fraction = s.coma_separation_px != 0.0 ? p_.coma_fraction : 0.0;
  return s;
}

PsfPtr FieldPsfModel::at(double fx, double fy) const {
  const FieldPsfShape s = shape(fx, fy);
  const double angle_deg = s.azimuth_rad * 180.0 / std::numbers::pi;
  const GaussianParams core{s.sigma_radial_px, s.sigma_tangential_px, angle_deg};
  if (s.coma_fraction == 0.0) {
    if (s.sigma_radial_px == p_.base_sigma_px && s.sigma_tangential_px == p_.base_sigma_px)
      return std::make_shared<GaussianPsf>(GaussianParams::circular(p_.base_sigma_px), q_);
    return std::make_shared<GaussianPsf>(core, q_);
  }
  const double ex = std::cos(s.azimuth_rad), ey = std::sin(s.azimuth_rad);
  const double q = s.coma_fraction, d = s.coma_separation_px;
  // The lobe's width ratio ramps from 1 to coma_sigma_factor as it separates
  // from the core (full ratio once |d| >= the core's radial sigma), so the PSF
  // is continuous in H and equals the base PSF in the limit H -> 0.
  const double ramp = std::min(1.0, std::abs(d) / s.sigma_radial_px);
  const double r = 1.0 + (p_.coma_sigma_factor - 1.0) * ramp;
  const GaussianParams lobe{r * s.sigma_radial_px, r * s.sigma_tangential_px, angle_deg};
  return std::make_shared<GaussianMixturePsf>(
      std::vector<GaussianComponent>{{1.0 - q, -q * d * ex, -q * d * ey, core},
                                     {q, (1.0 - q) * d * ex, (1.0 - q) * d * ey, lobe}},
      q_);
}

}  // namespace starsim::optics
