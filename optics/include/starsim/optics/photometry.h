#pragma once
// Photometry: visual magnitude -> photons and photo-electrons per exposure.
//
//   parameter                    unit             default  meaning
//   zero_point_photons_per_s_m2  photons/(s m^2)  8.8e9    photon flux of a V = 0 star above
//                                                          the atmosphere (Bessell 1979, 3640 Jy in V)
//   aperture_m                   m                0.03     entrance pupil diameter D (> 0)
//   transmission                 1                0.8      optics transmission tau, (0, 1]
//   qe                           1                0.5      detector quantum efficiency, (0, 1]
//   band_factor                  1                1.0      k_band: detected band / V band
//                                                          photon ratio (> 0)
//   (defaults: the example of docs/physics.md section 6)
//
//   N_photons   = F0 10^(-0.4 m) (pi D^2 / 4) tau t k_band     (Pogson's magnitude scale)
//   N_electrons = N_photons * qe
// Example: D = 30 mm, tau 0.8, QE 0.5, t = 0.1 s, m = 6 -> 990.5 e-.
// When a PolychromaticPsf already weights by a QE curve, set qe here to the
// band-averaged QE of that curve, not a second factor on top of it.
namespace starsim::optics {

struct PhotometryParams {
  double zero_point_photons_per_s_m2 = 8.8e9;
  double aperture_m = 0.03;
  double transmission = 0.8;
  double qe = 0.5;
  double band_factor = 1.0;
  // Throws ParamError(field name, reason).
  void validate() const;
};

class Photometry {
 public:
  explicit Photometry(const PhotometryParams& p);
  const PhotometryParams& params() const { return p_; }

  // Photons reaching the detector (after the optics, before QE).
  double photons(double magnitude, double exposure_s) const;
  double electrons(double magnitude, double exposure_s) const;
  // Inverse of electrons(): the magnitude that yields `electrons` in `exposure_s`.
  double magnitude(double electrons, double exposure_s) const;

 private:
  PhotometryParams p_;
  double photons_per_s_at_m0_ = 0;  // F0 (pi D^2 / 4) tau k_band
};

}  // namespace starsim::optics
