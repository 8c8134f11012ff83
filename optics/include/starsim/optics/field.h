#pragma once
// FieldPsfModel: field-dependent Gaussian PSF, Seidel style (Born & Wolf,
// Principles of Optics, ch. 5, primary aberrations: coma grows like H, astigmatism and field
// curvature like H^2, H the field height).
//
//   parameter                 unit        default  meaning
//   base_sigma_px             px          1.0      PSF sigma on axis (> 0)
//   curvature_px_per_deg2     px/deg^2    0        field curvature: sigma c H^2 added in
//                                                  quadrature in every direction
//   astigmatism_px_per_deg2   px/deg^2    0        astigmatism: a further sigma a H^2 added in
//                                                  quadrature along the radial direction only
//   coma_px_per_deg           px/deg      0        coma: separation b H of a comatic lobe from
//                                                  the core along the radial direction
//                                                  (b > 0: lobe outward, away from the axis)
//   coma_fraction             1           0.3      flux fraction of the lobe, in [0, 1)
//   coma_sigma_factor         1           1.5      lobe widths / core widths once the lobe has
//                                                  separated (|b H| >= sigma_radial; > 0)
//
// At field height H (deg), radial direction e (image azimuth of the star as
// seen from the principal point, atan2(tan fy, tan fx)):
//   sigma_radial     = sqrt(s0^2 + (c H^2)^2 + (a H^2)^2)
//   sigma_tangential = sqrt(s0^2 + (c H^2)^2)
//   core: weight 1 - q, centre -q b H e, widths (sigma_radial, sigma_tangential)
//   lobe: weight q,     centre (1 - q) b H e, widths r x core,
//         r = 1 + (coma_sigma_factor - 1) min(1, |b H| / sigma_radial)
//         (r ramps with the separation, so the PSF is continuous in H and
//         tends to the base PSF as H -> 0)
// so the light centroid (the star's truth position) stays at the origin, and
// the lobe makes the spot asymmetric (a comet-like tail, third moment along e
// with the sign of b). The lobe is a caricature of coma: fit coma_fraction and
// coma_sigma_factor to a ray-traced or measured PSF where one is available.
// At H = 0 (or with all coefficients 0) at() returns a plain circular
// GaussianPsf with base_sigma_px, i.e. exactly the base PSF.
#include "starsim/optics/camera.h"  // field_height_deg, field_azimuth_rad
#include "starsim/optics/gaussian.h"
#include "starsim/optics/psf.h"

namespace starsim::optics {

struct FieldPsfParams {
  double base_sigma_px = 1.0;
  double curvature_px_per_deg2 = 0.0;
  double astigmatism_px_per_deg2 = 0.0;
  double coma_px_per_deg = 0.0;
  double coma_fraction = 0.3;
  double coma_sigma_factor = 1.5;
  // Throws ParamError(field name, reason).
  void validate() const;
};

// The PSF's shape at one field point (all lengths in px).
struct FieldPsfShape {
  double field_height_deg = 0.0;
  double azimuth_rad = 0.0;        // radial direction in the image
  double sigma_radial_px = 0.0;
  double sigma_tangential_px = 0.0;
  double coma_separation_px = 0.0; // lobe centre - core centre, along the radial direction
  double coma_fraction = 0.0;      // 0 when there is no lobe
};

class FieldPsfModel {
 public:
  explicit FieldPsfModel(const FieldPsfParams& p, QuadratureParams q = {});

  const FieldPsfParams& params() const { return p_; }
  FieldPsfShape shape(double field_x_deg, double field_y_deg) const;
  // The PSF (centred on its light centroid) of a star at these field angles.
  PsfPtr at(double field_x_deg, double field_y_deg) const;

 private:
  FieldPsfParams p_;
  QuadratureParams q_;
};

}  // namespace starsim::optics
