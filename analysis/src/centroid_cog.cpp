// Plain centre of gravity over the thresholded pixels, weights f_i - B.
//   name           unit  default
//   threshold_dn   DN    -inf
//   background_dn  DN    0
//   noise          -     NoiseModel{}
#include "starsim/analysis/centroid_cog.h"

#include <cmath>

#include "centroid_moments.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

void CogParams::validate() const {
  require(!std::isnan(threshold_dn) && threshold_dn != std::numeric_limits<double>::infinity(),
          "threshold_dn", "must be a number below +inf (-inf = all pixels)");
  require(std::isfinite(background_dn), "background_dn", "must be finite");
  noise.validate();
}

Cog::Cog(const CogParams& p) : p_(p) { p_.validate(); }

Centroid Cog::compute(const ImageF& img, const Window& roi) const {
  const double t = p_.threshold_dn, b = p_.background_dn;
  return detail::weighted_centroid(img, roi, p_.noise, [t, b](double f) {
    if (!(f >= t)) return detail::PixelWeight{false, 0.0, 0.0, 0.0};
    return detail::PixelWeight{true, f - b, 1.0, f - b};
  });
}

}  // namespace starsim::analysis
