#pragma once
// PolychromaticPsf: photon-weighted sum of monochromatic Airy PSFs (optionally
// each defocused by the same geometric blur disc) over a sampled spectrum.
//
//   parameter            unit  default  meaning
//   temperature_K        K     5772     blackbody temperature (> 0; default: solar Teff,
//                                       IAU 2015 Resolution B3)
//   wavelength_min_m     m     400e-9   lower end of the band (> 0)
//   wavelength_max_m     m     1000e-9  upper end (> wavelength_min_m)
//   wavelength_samples   1     16       number of equal bins, sampled at their centres (1..256)
//   qe_curve             -     empty    (wavelength_m, qe) points, wavelength increasing,
//                                       0 <= qe <= 1, interpolated linearly, 0 outside
//                                       the points; empty: qe = 1
//   (the Airy optics: AiryParams, its wavelength_m ignored; defocus: DefocusParams)
//
//   numerics (PolychromaticNumerics, accuracy only):
//   quadrature               -  {8, 2}  radial quadrature (as RadialPsf; also for defocus)
//   table_samples_per_scale  1  32      summed-profile table step = smallest ring spacing / this
//
// Weights: photon spectral density of a blackbody, B_lambda lambda / (h c) =
// 2 c / lambda^4 / (exp(h c / (lambda k T)) - 1) (Planck's law per unit
// wavelength divided by the photon energy), times QE(lambda), times the bin
// width, normalised to sum 1 so that the PSF has unit flux.
// profile = sum_i w_i p_i(r), tabulated (RadialTable, quintic) out to sqrt2 * cap + 1 px,
// summed directly beyond; encircled_energy = sum_i w_i EE_i(r).
// Defocused: the geometric blur disc is the same at every wavelength, so the
// focused polychromatic PSF is convolved with it once (DefocusPsf with this
// PSF as its core) instead of blurring each wavelength.
// radius() cap: the largest cap of the monochromatic PSFs (+ R when defocused).
#include <memory>
#include <span>
#include <vector>

#include "starsim/optics/airy.h"
#include "starsim/optics/defocus.h"
#include "starsim/optics/radial.h"

namespace starsim::optics {

struct QePoint {
  double wavelength_m = 0.0;
  double qe = 0.0;
};

struct PolychromaticParams {
  double temperature_K = 5772.0;
  double wavelength_min_m = 400e-9;
  double wavelength_max_m = 1000e-9;
  int wavelength_samples = 16;
  std::vector<QePoint> qe_curve;

  // Throws ParamError(field name, reason), including "qe_curve" when the
  // curve is zero over the whole band.
  void validate() const;
};

struct SpectralSample {
  double wavelength_m;
  double weight;  // photon fraction detected in this bin; weights sum to 1
};

// QE at a wavelength from a (wavelength_m, qe) curve (linear; 0 outside; 1 if empty).
double interpolate_qe(std::span<const QePoint> curve, double wavelength_m);
// Sample wavelengths and normalised photon weights (see the table above).
std::vector<SpectralSample> spectral_samples(const PolychromaticParams& p);

struct PolychromaticNumerics {
  QuadratureParams quadrature{};
  int table_samples_per_scale = 32;
  void validate() const;
};

class PolychromaticPsf final : public RadialPsf {
 public:
  PolychromaticPsf(const PolychromaticParams& p, const AiryParams& optics,
                   const PolychromaticNumerics& n = {});
  // Each monochromatic Airy PSF convolved with the same geometric blur disc.
  // table_samples_per_scale also sets the DefocusNumerics of the blur.
  PolychromaticPsf(const PolychromaticParams& p, const AiryParams& optics, const DefocusParams& defocus,
                   const PolychromaticNumerics& n = {});

  // Cost of the tables the constructor builds (the summed profile, and with
  // `defocus` the blurred one); validates p, optics and n (ParamError).
  static TableCost table_cost(const PolychromaticParams& p, const AiryParams& optics,
                              const PolychromaticNumerics& n = {}, const DefocusParams* defocus = nullptr);

  std::span<const SpectralSample> samples() const { return samples_; }
  // Photon-weighted mean wavelength of the detected light.
  double mean_wavelength_m() const;

  double profile(double r_px) const override;
  double encircled_energy(double r_px) const override;
  double radial_scale_px() const override;
  double max_radius_px() const override;

 private:
  double direct_profile(double r) const;
  std::vector<SpectralSample> samples_;
  std::vector<std::shared_ptr<const AiryPsf>> mono_;
  double scale_ = 1, cap_ = 0;
  RadialTable table_;
  std::shared_ptr<const DefocusPsf> blur_;  // defocused: the blurred version of the above
};

}  // namespace starsim::optics
