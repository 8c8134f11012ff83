#pragma once
// Plain centre of gravity over the thresholded pixels:
//   x = sum(x_i w_i) / sum(w_i),  w_i = f_i - B for f_i >= T, else 0.
// With B = 0 the weights are the raw values f_i (what many star trackers do);
// with B = the sky level it is the background-subtracted centre of gravity.
// T = -inf uses every pixel of the ROI (then the estimator is the unbiased
// first moment for B equal to the true background).
//
// Parameters (CogParams):
//   name           unit  default  meaning
//   threshold_dn   DN    -inf     T, pixels with f_i >= T take part
//   background_dn  DN    0        B, subtracted from the pixels that take part
//   noise          -     {}       per-pixel NoiseModel for sigma_x, sigma_y
//
// flux = sum(f_i - B) over the pixels that take part. Uncertainty:
// var(x) = sum(var_i (x_i - x)^2) / (sum w_i)^2 (first order).
#include <limits>

#include "starsim/analysis/centroid.h"

namespace starsim::analysis {

struct CogParams {
  double threshold_dn = -std::numeric_limits<double>::infinity();
  double background_dn = 0.0;
  NoiseModel noise;
  void validate() const;  // threshold_dn not NaN and not +inf, background_dn finite, noise valid
};

class Cog final : public Centroider {
 public:
  explicit Cog(const CogParams& p);
  Centroid compute(const ImageF& img, const Window& roi) const override;
  const CogParams& params() const { return p_; }

 private:
  CogParams p_;
};

}  // namespace starsim::analysis
