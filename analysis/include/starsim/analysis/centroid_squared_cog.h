#pragma once
// Squared-weighted centre of gravity:
//   x = sum(x_i h_i^2) / sum(h_i^2),  h_i = f_i - M if f_i >= M, else 0.
// Squaring favours the bright core, which lowers the weight of noisy wings.
//
// Parameters (SquaredCogParams):
//   name          unit  default  meaning
//   threshold_dn  DN    0        M
//   noise         -     {}       per-pixel NoiseModel for sigma_x, sigma_y
//
// flux = sum(h_i) (DN above the threshold, not the sum of squares).
// Uncertainty: d x / d f_j = 2 h_j (x_j - x) / sum(h^2), so
// var(x) = 4 sum(h_i^2 var_i (x_i - x)^2) / (sum h_i^2)^2 (first order).
#include "starsim/analysis/centroid.h"

namespace starsim::analysis {

struct SquaredCogParams {
  double threshold_dn = 0.0;
  NoiseModel noise;
  void validate() const;  // threshold_dn finite, noise valid
};

class SquaredCog final : public Centroider {
 public:
  explicit SquaredCog(const SquaredCogParams& p);
  Centroid compute(const ImageF& img, const Window& roi) const override;
  const SquaredCogParams& params() const { return p_; }

 private:
  SquaredCogParams p_;
};

}  // namespace starsim::analysis
