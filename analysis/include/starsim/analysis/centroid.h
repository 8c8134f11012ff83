#pragma once
// Centroider: one small interface for every star-position estimator.
//
// An estimator measures the star in a region of interest (ROI) of an image.
// The image may itself be a window of a larger frame (Image::origin_x/y), and
// the ROI is given in full-frame pixel coordinates, like the result. Pixel
// convention (docs/physics.md section 1): 0-based, x = column, y = row, pixel (i, j)
// centred at (i, j).
//
// Error policy (one rule for all estimators):
//  - invalid parameters throw starsim::ParamError when the estimator is built;
//  - bad data never throw: compute() returns a Centroid whose ok() is false and
//    whose flags say why (empty ROI, ROI outside the image, no pixel above the
//    threshold, fit failure). describe_centroid_flags() turns them into text.
//
// Uncertainties: each estimator propagates the per-pixel NoiseModel (below)
// through its own formula to first order and reports 1-sigma estimates.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "starsim/core/image.h"

namespace starsim::analysis {

// Per-pixel noise of a linear camera, in DN (EMVA 1288 linear model):
//   var(f) = max(f - offset, 0) / g + read^2 + quantization
// with f the pixel value in DN and g the conversion gain in e-/DN (1/g is
// EMVA 1288's system gain K in DN/e-). Set the terms from the camera's
// photon-transfer curve. One gain convention everywhere: e-/DN, as the
// scenario's detector.gain_e_per_dn, extract's --gain and FITS GAIN.
struct NoiseModel {
  double gain_e_per_dn = 1.0;             // g, electrons per DN (> 0)
  double offset_dn = 0.0;                 // DN of a pixel with zero electrons (bias / black level)
  double read_noise_dn = 0.0;             // signal-independent noise (read, dark), DN rms (>= 0)
  double quantization_dn2 = 1.0 / 12.0;   // ADC quantisation variance, DN^2 (EMVA 1288: 1/12)
  double saturation_dn = std::numeric_limits<double>::infinity();  // f >= this is saturated

  // Variance (DN^2) of a pixel whose expected (or observed) value is f DN.
  double variance_dn2(double f) const {
    const double s = f - offset_dn;
    return (1.0 / gain_e_per_dn) * (s > 0.0 ? s : 0.0) + read_noise_dn * read_noise_dn + quantization_dn2;
  }
  bool saturated(double f) const { return f >= saturation_dn; }
  // Throws ParamError: gain_e_per_dn > 0, read_noise_dn >= 0, quantization_dn2 >= 0,
  // read_noise_dn^2 + quantization_dn2 > 0 (a zero-signal pixel must have a variance).
  void validate() const;
};

// Bits of Centroid::flags. Errors (ok() false) in the low byte, warnings above.
enum CentroidFlag : std::uint32_t {
  kCentroidEmptyRoi = 1u << 0,        // error: the ROI has no pixels
  kCentroidRoiOutside = 1u << 1,      // error: the ROI does not overlap the image
  kCentroidNoSignal = 1u << 2,        // error: no pixel above threshold / weights sum <= 0
  kCentroidFitFailed = 1u << 3,       // error: the fit diverged or its matrix is singular
  kCentroidLeftRoi = 1u << 4,         // error: the iteration left the ROI
  kCentroidRoiClipped = 1u << 8,      // warning: ROI partly outside the image, clipped
  kCentroidSaturated = 1u << 9,       // warning: a pixel in the ROI is saturated
  kCentroidNotConverged = 1u << 10,   // warning: iteration limit reached before tolerance
};
inline constexpr std::uint32_t kCentroidErrorMask = 0xffu;

// "no pixel above threshold, ROI clipped", or "ok" for 0.
std::string describe_centroid_flags(std::uint32_t flags);

struct Centroid {
  double x = std::numeric_limits<double>::quiet_NaN();        // full-frame column, px
  double y = std::numeric_limits<double>::quiet_NaN();        // full-frame row, px
  double flux = 0.0;      // DN; what it measures is stated by each estimator
  double sigma_x = std::numeric_limits<double>::quiet_NaN();  // 1-sigma uncertainty of x, px
  double sigma_y = std::numeric_limits<double>::quiet_NaN();  // 1-sigma uncertainty of y, px
  Window roi;             // pixels actually used (the ROI clipped to the image)
  int npix = 0;           // pixels that entered the estimate
  int iterations = 0;     // iterative estimators: iterations done
  std::uint32_t flags = 0;
  bool ok() const { return (flags & kCentroidErrorMask) == 0; }
};

// Implementations are immutable after construction; compute() is const and
// keeps no state, so one centroider may be used from many threads at once.
class Centroider {
 public:
  virtual ~Centroider() = default;
  // Position of the star in `roi` (full-frame pixel coordinates) of `img`.
  virtual Centroid compute(const ImageF& img, const Window& roi) const = 0;
};

// Square ROI of side 2*half_width_px + 1 centred on pixel (px, py), full-frame.
Window square_window(int px, int py, int half_width_px);

}  // namespace starsim::analysis
