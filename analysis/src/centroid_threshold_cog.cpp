// Thresholded centre of gravity, eq. (1)-(2) of the seed (Hu et al. 2017).
//   name          unit  default
//   threshold_dn  DN    0
//   noise         -     NoiseModel{}
#include "starsim/analysis/centroid_threshold_cog.h"

#include <cmath>

#include "centroid_moments.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

void ThresholdCogParams::validate() const {
  require(std::isfinite(threshold_dn), "threshold_dn", "must be finite");
  noise.validate();
}

ThresholdCog::ThresholdCog(const ThresholdCogParams& p) : p_(p) { p_.validate(); }

Centroid ThresholdCog::compute(const ImageF& img, const Window& roi) const {
  const double m = p_.threshold_dn;
  return detail::weighted_centroid(img, roi, p_.noise, [m](double f) {
    // Eq. 2 of Hu 2017: h_i = f_i - M for f_i >= M, else 0.
    if (!(f >= m)) return detail::PixelWeight{false, 0.0, 0.0, 0.0};
    return detail::PixelWeight{true, f - m, 1.0, f - m};
  });
}

}  // namespace starsim::analysis
