#pragma once
// IntegratedModel: position-domain bias obtained by integrating a step-domain
// fit P(u) ~ DX (docs/physics.md section 3.2: DX ~ step * e'(u)), so that the seed's
// step-domain formula can correct single centroids, x_corr = x - eps(UX).
//
// Derivation. True positions s_i = s_0 + i h, measured x_i = s_i + e(s_i).
// Write the bias as a function of the MEASURED coordinate, eps(x) = e(s(x))
// (period 1), which is what a tracker can evaluate. With mean(dx) = h,
// DX_i = eps(x_{i+1}) - eps(x_i) while the measured spacing is dx = h + DX,
// so to first order d eps/du = P/(h + P) (= e'/(1 + e'), docs/physics.md's
// DX ~ h e' seen in measured coordinates). Exactly, the data fix eps only
// through the step map F(X) = X + h + P(X): eps(F(X)) - eps(X) = P(X).
// Interpolating the steps by a flow dX/dt = w(X) with X(t+1) = F(X(t))
// (w = (h+P)(1 - P'/2 + ...)) and eps' = 1 - h/w gives, to second order:
//   "measured": eps(u) = I(u) - (h/2) ln((h + P(u))/h) + c,
//               I(u) = integral_0^u P/(h+P) dv
//   "linear":   eps(u) = (1/h) integral_0^u P dv - P(u)/2 + c
//               (docs/physics.md's e = (1/h) int P plus the same half-step shift;
//               off at O(e'^2): 30x worse than "measured" on the sigma = 0.3 px
//               centre-of-gravity curve, see test_compensation)
// - The log (~ P/2 - P^2/(4h)) term moves the seed's start-of-step abscissa
//   UX_i = frac(x_i) to the step's middle. The residual of the second-order
//   formula is ~ h^2 d3eps/du3 (2e-4 px on that curve at the 0.0316 px step).
// - Closure: eps must be periodic, I(1) = 0. It is not exactly, because
//   DX = dx - mean(dx) and mean(dx) differs from the true step when the run
//   spans a non-integer number of pixels (by (eps(x_n) - eps(x_0))/n), and a
//   polynomial is not periodic. The step bias delta = mean(dx) - h_true is
//   solved from periodicity: P -> P + delta, h -> h - delta (the predicted
//   local step h + P is unchanged), delta = -int P/D / int 1/D with D = h + P
//   (or h). I(1) before the fix is reported as closure_px, delta as step_bias_px.
// - Wrap: for a polynomial P the shift (log) term keeps P's own jump between
//   u -> 1 and u = 0; u outside P's fitted range uses P's clamped end value.
// - The constant c is not observable in the step domain: rule "zero_mean"
//   sets the mean of eps over one period to 0 (equal to the mean bias over
//   a period of true positions, since ds = (1 - eps') dx and the integral of
//   eps eps' over a period vanishes); rule "calibration" chooses c so that the
//   corrected positions of a calibration run with truth have zero mean error.
// The "measured" form needs the predicted local step h + P(u) to keep the sign
// of h and at least 2% of its size everywhere: a fit predicting a stalled or
// backward-moving centroid (a staircase with flat treads) is rejected with a
// ParamError naming "form" (use "linear" or a position-domain fit there).
//
// Parameters (IntegrationParams)
// | name       | unit | default    | meaning                                        |
// |------------|------|------------|------------------------------------------------|
// | form       | -    | "measured" | "measured" or "linear" (above)                 |
// | constant   | -    | "zero_mean"| "zero_mean" or "calibration" (needs truth)     |
// | step_px    | px   | 0 (= fit's)| h: the mean(dx) the DX were taken about; 0 =   |
// |            |      |            | the step model's stats().step_px               |
// Numerical knob: table_size (default 4096) cells of a table on [0, 1],
// integrated with 4-point Gauss-Legendre per cell, linear interpolation
// (error ~ eps''/(8 N^2), below 1e-7 px for N = 4096 and |eps''| < 10 px).
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/compensation_series.h"

#include <memory>
#include <string>
#include <vector>

namespace starsim::analysis {

struct IntegrationParams {
  std::string form = "measured";      // "measured" | "linear"
  std::string constant = "zero_mean"; // "zero_mean" | "calibration"
  double step_px = 0.0;               // h (px); 0: the step model's stats().step_px
  int table_size = 4096;              // numerical knob: table cells on [0, 1]
  void validate() const;
};

class IntegratedModel final : public CompensationModel {
 public:
  // Builds the table. offset_px is the constant c added to the zero-mean
  // table (0 for rule "zero_mean"). Throws ParamError as described above.
  IntegratedModel(std::shared_ptr<const SeriesModel> step_model, double step_px,
                  std::string form, int table_size, double offset_px,
                  std::string constant_rule);

  std::string method() const override { return "integrated"; }
  Domain domain() const override { return Domain::Position; }
  double evaluate(double u, double v = 0.0) const override;
  nlohmann::json parameters_json() const override;

  const SeriesModel& step_model() const { return *step_; }
  double step_px() const { return h_; }
  const std::string& form() const { return form_; }
  double offset_px() const { return offset_; }
  double closure_px() const { return closure_; }    // I(1) before the closure fix
  double step_bias_px() const { return delta_; }    // mean(dx) - h_true (px)

 private:
  std::shared_ptr<const SeriesModel> step_;
  double h_;
  std::string form_, rule_;
  int n_;
  double offset_, closure_ = 0.0, delta_ = 0.0;
  std::vector<double> table_;  // n_ + 1 values of the zero-mean eps at u = j / n_
};

// Integrate a step-domain model. `calibration` is needed for constant
// "calibration" (it must have truth) and ignored otherwise.
std::shared_ptr<const IntegratedModel> integrate_step_model(
    std::shared_ptr<const SeriesModel> step_model, const IntegrationParams& p,
    const AxisSeries* calibration = nullptr);

}  // namespace starsim::analysis
