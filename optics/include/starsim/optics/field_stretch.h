#pragma once
// Field-dependent aberrations (field.h) on any base PSF, not only a circular
// Gaussian: the same Seidel-style growth of width with field height H
// (curvature and astigmatism like H^2, coma like H) applied to an Airy,
// defocus, polychromatic, tabulated or elliptical Gaussian PSF.
//
// Gaussian bases are exact: the field's widths add in quadrature, as
// covariances (Sigma = Sigma_base + R_e diag((cH^2)^2 + (aH^2)^2, (cH^2)^2) R_e^T,
// e the radial direction), so an elliptical base stays a (rotated) Gaussian.
// Other bases are stretched: the core is the base PSF scaled by
// s_r = sigma_radial / sigma_b along the radial direction and by
// s_t = sigma_tangential / sigma_b across it (field.h's widths with
// base_sigma_px = sigma_b, the base's Gaussian-equivalent sigma FWHM / 2.3548),
// and the coma lobe a copy scaled by the lobe's ratio r, with field.h's
// weights and offsets (the light centroid stays at the origin). A stretch
// keeps the base's profile (an Airy pattern's rings stretched with it); it
// equals adding the aberration blur in quadrature for a Gaussian profile and
// is a first-order stand-in for it otherwise (use a tabulated PSF from a
// ray trace where the real spot is known).
//
//   StretchedPsf component   unit  meaning
//   weight                   1     flux fraction (weights sum to 1)
//   offset_x_px, offset_y_px px    component centre relative to the light centroid
//   scale_radial, _tangential 1    stretch along / across angle_rad (> 0)
//   angle_rad                rad   radial direction in the image
#include <vector>

#include "starsim/optics/field.h"
#include "starsim/optics/psf.h"

namespace starsim::optics {

struct StretchComponent {
  double weight = 1.0;
  double offset_x_px = 0.0, offset_y_px = 0.0;
  double scale_radial = 1.0, scale_tangential = 1.0;
  double angle_rad = 0.0;
};

// Sum of stretched, shifted copies of one base PSF:
//   p(d) = sum_k w_k / (s_r s_t) base(R(a) diag(1/s_r, 1/s_t) R(-a) (d - c_k)).
// Pixel integrals by the quadrature of `q` (Psf defaults).
class StretchedPsf final : public Psf {
 public:
  // Throws ParamError("weight" / "scale") on non-positive scales or weights not summing to 1.
  StretchedPsf(PsfPtr base, std::vector<StretchComponent> components, QuadratureParams q = {});
  double density(double dx, double dy) const override;
  double radius(double eps) const override;
  const std::vector<StretchComponent>& components() const { return c_; }

 private:
  PsfPtr base_;
  std::vector<StretchComponent> c_;
};

// The Gaussian-equivalent sigma of a PSF, FWHM / 2.3548, the FWHM measured
// along x and y through the centre (mean of the two), by bisection on density().
double gaussian_equivalent_sigma(const Psf& psf);

// The base PSF at field point (fx, fy) deg with field.h's aberrations (field.base_sigma_px is ignored:
// the base's own width is used). H = 0 or zero coefficients: the base itself.
PsfPtr field_psf_at(const FieldPsfParams& field, const PsfPtr& base, double fx_deg, double fy_deg,
                    QuadratureParams q = {});
// The same for an (elliptical) Gaussian base, exactly (covariances add).
PsfPtr field_psf_at(const FieldPsfParams& field, const GaussianParams& base, double fx_deg, double fy_deg,
                    QuadratureParams q = {});

}  // namespace starsim::optics
