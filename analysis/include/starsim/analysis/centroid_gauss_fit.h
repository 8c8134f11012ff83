#pragma once
// Pixel-integrated Gaussian least-squares fit (Levenberg-Marquardt,
// Marquardt 1963, with Eigen). Model of pixel (i, j), local coordinates:
//   m_ij = B + F * [Phi((i+0.5-x0)/sx) - Phi((i-0.5-x0)/sx)]
//                * [Phi((j+0.5-y0)/sy) - Phi((j-0.5-y0)/sy)]
// Phi the standard normal CDF. Chi-square weights 1/var from the NoiseModel:
// first evaluated at the data, then (reweight) at the fitted model, which
// makes the estimate close to the Poisson maximum-likelihood one.
// Saturated pixels (NoiseModel::saturation_dn) are left out of the fit.
//
// Parameters (GaussFitParams):
//   name            unit  default     meaning
//   sigma_mode      -     "free"      "free" (sx = sy fitted), "fixed" (sx = sy = sigma_px),
//                                     "elliptical" (sx, sy fitted)
//   sigma_px        px    0           start (or fixed) width; 0 = from peak and flux
//   fit_background  -     true        B fitted; false: B = background_dn
//   background_dn   DN    NaN         fixed B, or the start value; NaN = median of the ROI border
//   uncertainty     -     "noise_model"  "noise_model": cov = (J^T W J)^-1;
//                                     "residuals": that times chi2 / (n - p)
//   noise           -     {}          per-pixel NoiseModel (weights, uncertainty, saturation)
// Accuracy knobs (GaussFitControl):
//   tolerance_px    px    1e-9        stop when the position step is shorter
//   max_iterations  -     50          LM iterations per pass
//   reweight        -     true        second pass with weights from the model
//
// flux = F (DN, the fitted total flux). Result flags: kCentroidFitFailed if the
// normal matrix is singular, F <= 0 or the width collapses; kCentroidLeftRoi if
// (x0, y0) leaves the ROI; kCentroidNotConverged (warning) at the iteration limit.
#include <limits>
#include <string>

#include "starsim/analysis/centroid.h"

namespace starsim::analysis {

enum class GaussSigmaMode { Free, Fixed, Elliptical };
enum class GaussUncertainty { NoiseModel, Residuals };

// "free" | "fixed" | "elliptical"; throws ParamError("sigma_mode", ...) otherwise.
GaussSigmaMode parse_gauss_sigma_mode(const std::string& s);
std::string to_string(GaussSigmaMode m);
// "noise_model" | "residuals"; throws ParamError("uncertainty", ...) otherwise.
GaussUncertainty parse_gauss_uncertainty(const std::string& s);
std::string to_string(GaussUncertainty u);

struct GaussFitControl {
  double tolerance_px = 1e-9;
  int max_iterations = 50;
  bool reweight = true;
  void validate() const;  // tolerance_px > 0, max_iterations >= 1
};

struct GaussFitParams {
  GaussSigmaMode sigma_mode = GaussSigmaMode::Free;
  double sigma_px = 0.0;
  bool fit_background = true;
  double background_dn = std::numeric_limits<double>::quiet_NaN();
  GaussUncertainty uncertainty = GaussUncertainty::NoiseModel;
  NoiseModel noise;
  GaussFitControl control;
  // sigma_px >= 0 (> 0 when sigma_mode is fixed); background_dn finite when
  // fit_background is false; noise and control valid.
  void validate() const;
};

// Full fit result, for callers that want the width, background and covariance.
struct GaussFit {
  Centroid centroid;            // x, y, flux = F, sigma_x, sigma_y, flags
  double sigma_x_px = 0.0;      // fitted widths (equal unless elliptical)
  double sigma_y_px = 0.0;
  double background_dn = 0.0;   // fitted (or fixed) B
  double chi2 = 0.0;            // weighted residual sum of squares
  int dof = 0;                  // fitted pixels minus free parameters
  double flux_sigma = 0.0;      // 1-sigma of F, DN
};

class GaussFitCentroider final : public Centroider {
 public:
  explicit GaussFitCentroider(const GaussFitParams& p);
  Centroid compute(const ImageF& img, const Window& roi) const override;
  GaussFit fit(const ImageF& img, const Window& roi) const;
  const GaussFitParams& params() const { return p_; }

 private:
  GaussFitParams p_;
};

}  // namespace starsim::analysis
