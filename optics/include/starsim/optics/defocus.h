#pragma once
// DefocusPsf: geometric blur disc (uniform, diameter d) convolved with a
// radially symmetric core (circular Gaussian or Airy), normalised to unit flux.
//
//   parameter          unit  default  meaning
//   blur_diameter_px   px    0        geometric blur disc diameter d = |dz| / N (>= 0);
//                                     blur_diameter_px_from_defocus() converts dz, N, pitch
//   core               -     -        GaussianParams (sigma_x_px == sigma_y_px), AiryParams,
//                                     or any RadialPsf (e.g. a PolychromaticPsf)
//
//   numerics (DefocusNumerics, accuracy only):
//   quadrature               -   {8, 2}  radial quadrature (convolution and pixel integration)
//   table_samples_per_scale  1   32      profile table step = core scale / this within
//                                        R + max(4 px, 32 core scales); 2x coarser beyond
//                                        (core scale: Gaussian sigma, Airy ring spacing)
//
// Profile of the convolution at distance r from the centre, disc radius R = d/2
// (geometric blur of a uniformly filled pupil; the convolution written in polar
// coordinates around the evaluation point):
//   p(r) = 1/(pi R^2) [ EE_core(max(0, R - r))
//                      + integral_{|R-r|}^{R+r} p_core(s) s 2 acos((r^2 + s^2 - R^2)/(2 r s)) ds ]
// (the acos term is the angle of the circle of radius s around the point that
// lies inside the disc). Equivalent to the I0 form for a Gaussian core,
// 1/(pi R^2) integral_0^R rho/sigma^2 exp(-(r^2+rho^2)/(2 sigma^2)) I0(r rho/sigma^2) d rho,
// without its overflow. p(r) is tabulated at construction (RadialTable) out to
// R + sqrt2 * (core cap) + 1 px; beyond, the disc average of the core's r^-3
// tail (Airy, polychromatic) is taken from the mean-value expansion
// p_core(r) (1 + 9 R^2 / (8 r^2)) (error O(R^4 / r^4); the flux there uses the
// core's encircled energy averaged over one ring period); for a Gaussian core the
// core cap is 12 sigma and nothing is left there. Unit flux: with an Airy-like
// tail the table is kept as computed and the tail carries the remainder
// 1 - (table flux); a Gaussian-core table is rescaled to flux 1. raw_flux()
// reports table flux + estimated tail before that (1 up to numerical error).
// radius() cap: R + core cap (Gaussian 12 sigma, Airy max(32 px, 20 dark rings)).
#include <memory>

#include "starsim/optics/airy.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/radial.h"

namespace starsim::optics {

struct DefocusParams {
  double blur_diameter_px = 0.0;

  // d = |dz| / N (geometric optics, similar triangles), in pixels.
  static double blur_diameter_px_from_defocus(double defocus_m, double f_number, double pixel_pitch_m) {
    return (defocus_m < 0 ? -defocus_m : defocus_m) / f_number / pixel_pitch_m;
  }
  // Throws ParamError("blur_diameter_px", reason).
  void validate() const;
};

struct DefocusNumerics {
  QuadratureParams quadrature{};
  int table_samples_per_scale = 32;
  // Throws ParamError("order" | "subdivisions" | "table_samples_per_scale", reason).
  void validate() const;
};

class DefocusPsf final : public RadialPsf {
 public:
  // Gaussian core; it must be circular (sigma_x_px == sigma_y_px; angle ignored).
  DefocusPsf(const DefocusParams& p, const GaussianParams& core, const DefocusNumerics& n = {});
  DefocusPsf(const DefocusParams& p, const AiryParams& core, const DefocusNumerics& n = {});
  // Any radially symmetric core with unit flux.
  DefocusPsf(const DefocusParams& p, std::shared_ptr<const RadialPsf> core, const DefocusNumerics& n = {});

  // Cost of the profile table of a blur of `p` over a core of radial scale
  // `core_scale_px` and radius cap `core_cap_px` (as the constructor builds it).
  static TableCost table_cost(const DefocusParams& p, double core_scale_px, double core_cap_px,
                              const DefocusNumerics& n = {});
  // The same for the cores of the constructors (validates like them: ParamError).
  static TableCost table_cost(const DefocusParams& p, const GaussianParams& core, const DefocusNumerics& n = {});
  static TableCost table_cost(const DefocusParams& p, const AiryParams& core, const DefocusNumerics& n = {});

  const DefocusParams& params() const { return p_; }
  const RadialPsf& core() const { return *core_; }
  double blur_radius_px() const { return 0.5 * p_.blur_diameter_px; }
  // Flux of the computed profile before the final normalisation (1 up to numerical error).
  double raw_flux() const { return raw_flux_; }

  double profile(double r_px) const override;
  double encircled_energy(double r_px) const override;
  double radial_scale_px() const override { return core_->radial_scale_px(); }
  double max_radius_px() const override { return blur_radius_px() + core_->max_radius_px(); }

 private:
  DefocusParams p_;
  std::shared_ptr<const RadialPsf> core_;
  double tail_flux(double r) const;  // flux beyond r > table end
  RadialTable near_, far_;  // [0, split) fine, [split, end) coarse
  double table_end_ = 0, raw_flux_ = 1, tail_scale_ = 0;
};

}  // namespace starsim::optics
