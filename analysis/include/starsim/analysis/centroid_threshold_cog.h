#pragma once
// Thresholded centre of gravity: the seed's estimator, eq. (1)-(2) of
// Hu et al. 2017 (docs/physics.md section 8.1):
//   x = sum(x_i h_i) / sum(h_i),  h_i = f_i - M if f_i >= M, else 0.
//
// Parameters (ThresholdCogParams):
//   name          unit  default   meaning
//   threshold_dn  DN    0         M, subtracted from and applied to every pixel
//   noise         -     {}        per-pixel NoiseModel for sigma_x, sigma_y
//
// flux = sum(h_i) (DN above the threshold). Uncertainty: first-order
// propagation, var(x) = sum(var_i (x_i - x)^2) / (sum h_i)^2 over the pixels
// with f_i >= M (pixels crossing the threshold are not modelled).
#include "starsim/analysis/centroid.h"

namespace starsim::analysis {

struct ThresholdCogParams {
  double threshold_dn = 0.0;
  NoiseModel noise;
  void validate() const;  // threshold_dn finite, noise valid
};

class ThresholdCog final : public Centroider {
 public:
  explicit ThresholdCog(const ThresholdCogParams& p);
  Centroid compute(const ImageF& img, const Window& roi) const override;
  const ThresholdCogParams& params() const { return p_; }

 private:
  ThresholdCogParams p_;
};

}  // namespace starsim::analysis
