#pragma once
// One-dimensional series models of the sub-pixel coordinate u = UX, fitted by
// linear least squares (fit.h), in either domain:
//  - step domain:     DX_i ~ f(UX_i)            (the seed: Eq. 10 of Hu 2017)
//  - position domain: x_i - true_i ~ f(UX_i)    (direct fit to measured minus
//                     true positions; UX of the MEASURED centroid, which is
//                     what a star tracker has when it corrects a star)
//
// Methods and parameters (SeriesFitParams)
// | method     | model f(u)                                  | parameter     | default |
// |------------|---------------------------------------------|---------------|---------|
// | polynomial | sum_k m_k t^k, t = 2u - 1 (Eq. 10, scaled)  | order (deg.)  | 7       |
// | sine       | a sin 2 pi u + b cos 2 pi u + c             | -             |         |
// |            |  = A sin(2 pi u + phi) + c (Wei et al. 2013)|               |         |
// | fourier    | c + sum_k a_k sin 2 pi k u + b_k cos 2 pi k u| harmonics K  | 3       |
// | weighted   | weights 1/sigma^2 from the runs' std_error  | bool          | false   |
// The polynomial is clamped to the UX range of its calibration data (fit.h).
// Step-domain fits pool runs only when their steps agree within 5%.
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/fit.h"

#include <span>
#include <string>
#include <vector>

namespace starsim::analysis {

struct SeriesFitParams {
  std::string method = "polynomial";  // "polynomial" | "sine" | "fourier"
  int order = 7;                      // polynomial degree (Eq. 10: 7)
  int harmonics = 3;                  // K for "fourier" ("sine" is K = 1)
  bool weighted = false;              // weight by 1/std_error^2 (needs std_error)
  void validate() const;              // throws ParamError("method"/"order"/"harmonics")
  Basis1D basis() const;              // the basis (polynomial range [0, 1) before fitting)
};

class SeriesModel final : public CompensationModel {
 public:
  // From a basis and its coefficients (used by the fits and the JSON loader).
  // Throws ParamError when sizes disagree or a coefficient is not finite.
  SeriesModel(Axis axis, Domain domain, Basis1D basis, std::vector<double> coef,
              FitStats stats);

  std::string method() const override;  // "polynomial", "sine" (K = 1) or "fourier"
  Domain domain() const override { return domain_; }
  double evaluate(double u, double v = 0.0) const override;
  nlohmann::json parameters_json() const override;

  const Basis1D& basis() const { return basis_; }
  const std::vector<double>& coefficients() const { return coef_; }
  // Sine method: amplitude A >= 0 (px), phase phi (rad) and offset c (px) of
  // A sin(2 pi u + phi) + c. Throws unless the basis is Fourier with K = 1.
  struct Sine {
    double amplitude, phase, offset;
  };
  Sine sine() const;
  // Polynomial only: the coefficients m_0..m_d of the seed's form, a power
  // series in UX itself (Eq. 10), converted from the scaled variable t.
  std::vector<double> power_coefficients_in_ux() const;

 private:
  Domain domain_;
  Basis1D basis_;
  std::vector<double> coef_;
};

// Step domain (the seed, Eq. 10): fit DX_i against UX_i = frac(x_i) of the
// step's start, pooled over runs. Throws ParamError when a run has too few
// steps for the number of coefficients, the UX values do not determine them,
// or the runs' steps differ.
std::shared_ptr<const SeriesModel> fit_step_model(std::span<const AxisSeries> runs,
                                                  const SeriesFitParams& p);
std::shared_ptr<const SeriesModel> fit_step_model(const AxisSeries& run,
                                                  const SeriesFitParams& p);

// Position domain: fit e_i = x_i - true_i against UX_i = frac(x_i), pooled
// over runs (all must have truth).
std::shared_ptr<const SeriesModel> fit_position_model(std::span<const AxisSeries> runs,
                                                      const SeriesFitParams& p);
std::shared_ptr<const SeriesModel> fit_position_model(const AxisSeries& run,
                                                      const SeriesFitParams& p);

}  // namespace starsim::analysis
