// Field aberrations on any base PSF (field_stretch.h).
#include "starsim/optics/field_stretch.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include "starsim/core/error.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/gaussian_mixture.h"

namespace starsim::optics {

StretchedPsf::StretchedPsf(PsfPtr base, std::vector<StretchComponent> components, QuadratureParams q)
    : Psf(q), base_(std::move(base)), c_(std::move(components)) {
  q.validate();
  require(base_ != nullptr, "base", "no base PSF");
  require(!c_.empty(), "weight", "at least one component");
  double w = 0;
  for (const auto& c : c_) {
    require(std::isfinite(c.weight) && c.weight > 0, "weight", "component weights must be positive");
    require(std::isfinite(c.scale_radial) && c.scale_radial > 0 && std::isfinite(c.scale_tangential) &&
                c.scale_tangential > 0,
            "scale", "stretch factors must be positive");
    w += c.weight;
  }
  require(std::abs(w - 1.0) < 1e-12, "weight", "component weights must sum to 1");
}

double StretchedPsf::density(double dx, double dy) const {
  double acc = 0.0;
  for (const auto& c : c_) {
    const double ca = std::cos(c.angle_rad), sa = std::sin(c.angle_rad);
    const double x = dx - c.offset_x_px, y = dy - c.offset_y_px;
    // Radial / tangential coordinates, unstretched, back to the image frame.
    const double r = (ca * x + sa * y) / c.scale_radial, t = (-sa * x + ca * y) / c.scale_tangential;
    acc += c.weight / (c.scale_radial * c.scale_tangential) * base_->density(ca * r - sa * t, sa * r + ca * t);
  }
  return acc;
}

double StretchedPsf::radius(double eps) const {
  const double b = base_->radius(eps);
  double r = 0.0;
  for (const auto& c : c_)
    r = std::max(r, std::hypot(c.offset_x_px, c.offset_y_px) + std::max(c.scale_radial, c.scale_tangential) * b);
  return r;
}

double gaussian_equivalent_sigma(const Psf& psf) {
  const double peak = psf.density(0.0, 0.0);
  require(peak > 0 && std::isfinite(peak), "psf", "the PSF has no peak at its centre");
  auto half_width = [&](double ex, double ey) {
    double lo = 0.0, hi = 0.25;
    while (psf.density(hi * ex, hi * ey) > 0.5 * peak) {
      lo = hi;
      hi *= 2;
      require(hi < 1e4, "psf", "the PSF does not fall to half its peak within 10^4 px");
    }
    for (int i = 0; i < 60; ++i) {
      const double m = 0.5 * (lo + hi);
      (psf.density(m * ex, m * ey) > 0.5 * peak ? lo : hi) = m;
    }
    return 0.5 * (lo + hi);
  };
  const double fwhm = half_width(1, 0) + half_width(-1, 0) + half_width(0, 1) + half_width(0, -1);  // 2 FWHM
  return 0.5 * fwhm / kFwhmPerSigma;
}

namespace {
bool no_field(const FieldPsfParams& f, double fx, double fy) {
  return field_height_deg(fx, fy) == 0.0 ||
         (f.curvature_px_per_deg2 == 0.0 && f.astigmatism_px_per_deg2 == 0.0 && f.coma_px_per_deg == 0.0);
}
// The lobe's width ratio (field.h): ramps from 1 to coma_sigma_factor as the lobe separates.
double lobe_ratio(const FieldPsfParams& f, double separation, double sigma_radial) {
  return 1.0 + (f.coma_sigma_factor - 1.0) * std::min(1.0, std::abs(separation) / sigma_radial);
}
}  // namespace

PsfPtr field_psf_at(const FieldPsfParams& field, const PsfPtr& base, double fx, double fy, QuadratureParams q) {
  if (no_field(field, fx, fy)) return base;
  FieldPsfParams f = field;
  f.base_sigma_px = gaussian_equivalent_sigma(*base);
  const FieldPsfShape s = FieldPsfModel(f, q).shape(fx, fy);
  const double sr = s.sigma_radial_px / f.base_sigma_px, st = s.sigma_tangential_px / f.base_sigma_px;
  if (s.coma_fraction == 0.0) return std::make_shared<StretchedPsf>(base, std::vector<StretchComponent>{{1.0, 0, 0, sr, st, s.azimuth_rad}}, q);
  const double ex = std::cos(s.azimuth_rad), ey = std::sin(s.azimuth_rad), w = s.coma_fraction, d = s.coma_separation_px;
  const double r = lobe_ratio(f, d, s.sigma_radial_px);
  return std::make_shared<StretchedPsf>(
      base,
      std::vector<StretchComponent>{{1.0 - w, -w * d * ex, -w * d * ey, sr, st, s.azimuth_rad},
                                    {w, (1.0 - w) * d * ex, (1.0 - w) * d * ey, r * sr, r * st, s.azimuth_rad}},
      q);
}

PsfPtr field_psf_at(const FieldPsfParams& field, const GaussianParams& base, double fx, double fy, QuadratureParams q) {
  base.validate();
  if (no_field(field, fx, fy)) return std::make_shared<GaussianPsf>(base, q);
  // Covariance of the base plus that of the field terms along the radial direction e.
  const double H = field_height_deg(fx, fy), H2 = H * H, az = field_azimuth_rad(fx, fy);
  const double c = field.curvature_px_per_deg2 * H2, a = field.astigmatism_px_per_deg2 * H2;
  const double tb = base.angle_deg * std::numbers::pi / 180.0, cb = std::cos(tb), sb = std::sin(tb);
  const double vx = base.sigma_x_px * base.sigma_x_px, vy = base.sigma_y_px * base.sigma_y_px;
  double sxx = cb * cb * vx + sb * sb * vy, syy = sb * sb * vx + cb * cb * vy, sxy = cb * sb * (vx - vy);
  const double ce = std::cos(az), se = std::sin(az), vr = c * c + a * a, vt = c * c;
  sxx += ce * ce * vr + se * se * vt;
  syy += se * se * vr + ce * ce * vt;
  sxy += ce * se * (vr - vt);
  // Principal axes of the 2 x 2 covariance.
  const double mean = 0.5 * (sxx + syy), diff = 0.5 * (sxx - syy), rad = std::hypot(diff, sxy);
  const double angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  const GaussianParams core{std::sqrt(mean + rad), std::sqrt(std::max(mean - rad, 0.0)), angle * 180.0 / std::numbers::pi};
  const double d = field.coma_px_per_deg * H;
  if (d == 0.0 || field.coma_fraction == 0.0) return std::make_shared<GaussianPsf>(core, q);
  // The core's width along e, for the lobe's ramp.
  const double sig_e = std::sqrt(ce * ce * sxx + 2 * ce * se * sxy + se * se * syy);
  const double r = lobe_ratio(field, d, sig_e), w = field.coma_fraction;
  const GaussianParams lobe{r * core.sigma_x_px, r * core.sigma_y_px, core.angle_deg};
  return std::make_shared<GaussianMixturePsf>(
      std::vector<GaussianComponent>{{1.0 - w, -w * d * ce, -w * d * se, core},
                                     {w, (1.0 - w) * d * ce, (1.0 - w) * d * se, lobe}},
      q);
}

}  // namespace starsim::optics
