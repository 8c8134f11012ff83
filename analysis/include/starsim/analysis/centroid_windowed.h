#pragma once
// Windowed centre of gravity, SExtractor's XWIN_IMAGE / YWIN_IMAGE
// (Bertin, SExtractor manual v2.13 section 10.1.2): iterate
//   x <- x + 2 sum(w_i I_i (x_i - x)) / sum(w_i I_i),
//   w_i = exp(-((x_i - x)^2 + (y_i - y)^2) / (2 s^2)),  I_i = f_i - B,
// starting from the barycentre of max(f_i - B, 0) over the pixels f_i >= T.
// s is given, or s = d50 / 2.355 with d50 the half-light diameter measured
// around the starting point (SExtractor's choice). For a Gaussian star of
// width s the factor 2 makes the step a Newton step. Here the Gaussian weight
// is the aperture: all ROI pixels enter (SExtractor cuts at 4 s).
//
// Parameters (WindowedCogParams):
//   name           unit  default  meaning
//   sigma_px       px    0        s; 0 = from the half-light diameter
//   background_dn  DN    0        B, subtracted from every pixel
//   threshold_dn   DN    -inf     T, pixels used for the starting barycentre
//   noise          -     {}       per-pixel NoiseModel for sigma_x, sigma_y
// Accuracy knobs (WindowedCogControl):
//   convergence_px  px   2e-4     stop when the step is shorter (SExtractor)
//   max_iterations  -    16       SExtractor's WINPOS_NITERMAX
//
// flux = sum(f_i - B) over the ROI. Uncertainty: implicit differentiation of
// the fixed point F(x, y; I) = sum w_i I_i (x_i - x, y_i - y) = 0:
// cov = A^-1 C A^-T, A = dF/d(x, y), C = sum w_i^2 var_i (dx dy)^T (dx dy)
// (s treated as fixed). With flag kCentroidNotConverged the last iterate is returned.
#include <limits>

#include "starsim/analysis/centroid.h"

namespace starsim::analysis {

struct WindowedCogControl {
  double convergence_px = 2e-4;
  int max_iterations = 16;
  void validate() const;  // convergence_px > 0, max_iterations >= 1
};

struct WindowedCogParams {
  double sigma_px = 0.0;
  double background_dn = 0.0;
  double threshold_dn = -std::numeric_limits<double>::infinity();
  NoiseModel noise;
  WindowedCogControl control;
  void validate() const;
};

class WindowedCog final : public Centroider {
 public:
  explicit WindowedCog(const WindowedCogParams& p);
  Centroid compute(const ImageF& img, const Window& roi) const override;
  const WindowedCogParams& params() const { return p_; }

 private:
  WindowedCogParams p_;
};

}  // namespace starsim::analysis
