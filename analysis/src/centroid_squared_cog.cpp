// Squared-weighted centre of gravity, weights (f_i - M)^2 for f_i >= M.
//   name          unit  default
//   threshold_dn  DN    0
//   noise         -     NoiseModel{}
#include "starsim/analysis/centroid_squared_cog.h"

#include <cmath>

#include "centroid_moments.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

void SquaredCogParams::validate() const {
  require(std::isfinite(threshold_dn), "threshold_dn", "must be finite");
  noise.validate();
}

SquaredCog::SquaredCog(const SquaredCogParams& p) : p_(p) { p_.validate(); }

Centroid SquaredCog::compute(const ImageF& img, const Window& roi) const {
  const double m = p_.threshold_dn;
  return detail::weighted_centroid(img, roi, p_.noise, [m](double f) {
    if (!(f >= m)) return detail::PixelWeight{false, 0.0, 0.0, 0.0};
    const double h = f - m;
    return detail::PixelWeight{true, h * h, 2.0 * h, h};
  });
}

}  // namespace starsim::analysis
