#pragma once
// Detector: the EMVA 1288 linear camera model of docs/physics.md section 7, each
// stage switchable on its own. Immutable once built (copies share a pure
// cache of the flat-part Poisson table).
//
// | group      | header            | keys                                                   |
// |------------|-------------------|--------------------------------------------------------|
// | sensor     | sensor.h          | width_px, height_px                                    |
// | response   | pixel_response.h  | fill_x, fill_y, placement, offset_x_px, offset_y_px, prnu_rms |
// | dark       | dark.h            | dark_current_e_per_s, dsnu_e_per_s, hot_pixel_fraction, hot_pixel_rate_e_per_s, temperature_K, reference_temperature_K, doubling_K |
// | noise      | noise.h           | background_e_per_px_s, shot_noise, read_noise_e        |
// | full_well  | full_well.h       | full_well_e, blooming                                  |
// | adc        | adc.h             | gain_e_per_dn, bias_dn, adc_bits                       |
// (Key names are unique across the groups; defaults in each header. The
// defaults switch every stage off except shot noise: an ideal 16-bit sensor.)
//
// Per pixel i, for an exposure of t seconds (EMVA 1288 release 4.0 linear model):
//   1. s_i  = (expected_e_i + background * t) gain_i  PRNU on all photo-electrons (star + sky)
//   2. mu_i = s_i + rate_i * t                        dark current, DSNU, hot pixels
//   3. n_i  = Poisson(mu_i)   (mu_i if shot_noise off) one Poisson: sums of independent Poissons are Poisson
//   4. n_i  = min(n_i, full_well_e), or blooming      full_well.h
//   5. e_i  = n_i + read_noise_e * z_i                z_i ~ N(0, 1)
//   6. DN_i = clip(round(bias_dn + K e_i), 0, 2^adc_bits - 1), K = 1 / gain_e_per_dn
//
// Random numbers (core/rng.h), pixel index i = y * width_px + x in the FULL frame:
//   fixed patterns: CounterRng(seed, Stream::Prnu | Dsnu | HotPixel, 0, i), identical in every frame;
//   per frame: block 0 of CounterRng(seed, Stream::Shot, frame, i). The mean is split
//   into its flat part m0 = (background floor + dark floor) * t, the same for every pixel
//   (dark floor = max(0, dark - 3 dsnu) with DSNU, else the dark rate; background
//   floor = background * max(0, 1 - 3 prnu) with PRNU, else the background), and the rest:
//   word 0 -> Poisson(m0) (alias table), words 1, 2 -> Poisson(mu_i - m0) (inversion,
//   or PTRS's first trial); a pixel with mu_i < m0 draws Poisson(mu_i) from words 1, 2.
//   Word 3 -> read-noise normal. Rare extra draws: Poisson from blocks 1, 2, ... of
//   the same Shot item, the normal's slow path from CounterRng(seed, Stream::Read, frame, i).
// Every pixel is a pure function of its index, its input and the parameters,
// so results are bit-identical for any thread count and any window (except
// blooming trails crossing a window edge, see full_well.h).
#include <cstdint>
#include <memory>

#include "starsim/core/image.h"
#include "starsim/detector/adc.h"
#include "starsim/detector/dark.h"
#include "starsim/detector/full_well.h"
#include "starsim/detector/noise.h"
#include "starsim/detector/pixel_response.h"
#include "starsim/detector/sensor.h"
#include "starsim/optics/psf.h"

namespace starsim::detector {

struct FlatTableCache;

struct DetectorParams {
  SensorParams sensor;
  PixelResponseParams response;
  DarkParams dark;
  NoiseParams noise;
  FullWellParams full_well;
  AdcParams adc;
  void validate() const;  // throws ParamError(key, reason) for the first bad key
};

// The fixed patterns of one seed over one window, precomputed once so that
// repeated exposures (many frames, same seed) skip them. An empty image means
// the pattern is uniform: gain 1 (no PRNU) or dark rate
// DarkParams::mean_rate_e_per_s() (no DSNU, no hot pixels).
struct FixedPattern {
  std::uint64_t seed = 0;
  Window window;
  ImageF gain;          // 1 + PRNU
  ImageF dark_e_per_s;  // dark rate incl. DSNU, hot pixels, temperature
};

class Detector {
 public:
  explicit Detector(const DetectorParams& params);  // validates: throws ParamError
  const DetectorParams& params() const { return p_; }
  Window frame() const { return p_.sensor.frame(); }

  // Photosensitive rectangle of a pixel, for the optics' pixel integration.
  optics::PixelAperture aperture() const { return p_.response.aperture(); }

  // Largest DN a pixel can reach: the ADC limit or the DN of a full well
  // without read noise, whichever is lower (FITS SATURATE).
  double saturation_dn() const;

  // Fixed patterns of `window` (inside frame()) for `seed`. The values equal
  // those the exposures compute on the fly.
  FixedPattern fixed_pattern(std::uint64_t seed, const Window& window) const;

  // All take `expected_e`: a window image (origin = its full-frame position,
  // inside frame()) of expected photo-electrons per pixel for this exposure,
  // before PRNU, each >= 0 (std::invalid_argument otherwise). `exposure_s`
  // (>= 0) scales background and dark current. `patterns`, if given, must
  // come from fixed_pattern(seed, w) with w covering the window; without it
  // the patterns are computed on the fly (same values, slower).

  // Noise-free electrons: steps 1, 2 and 4 (clip or bloom), no noise.
  ImageD mean_electrons(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                        const FixedPattern* patterns = nullptr) const;
  // to_dn(mean_electrons(...)): the noise-free DN frame.
  ImageF noise_free_dn(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                       const FixedPattern* patterns = nullptr) const;
  // Step 6 alone on electrons (no read noise).
  ImageF to_dn(const ImageD& electrons) const;
  // The full chain for one frame: DN values (integers stored as float).
  ImageF expose(const ImageD& expected_e, double exposure_s, std::uint64_t seed,
                std::uint32_t frame, const FixedPattern* patterns = nullptr) const;

 private:
  DetectorParams p_;
  std::shared_ptr<FlatTableCache> flat_cache_;  // Poisson table of the flat part
};

}  // namespace starsim::detector
