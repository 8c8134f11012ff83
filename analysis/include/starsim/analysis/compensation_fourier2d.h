#pragma once
// Fourier2dModel (ours; the seed has no such model): the position bias along
// one axis as a function of BOTH measured sub-pixel coordinates,
//   e(u, v) = sum_{a,b} C_ab f_a(u) g_b(v),
// f = {1, cos 2 pi j u, sin 2 pi j u}_{j=1..Ku}, g likewise in v with Kv,
// u = frac of the coordinate along the axis (UX for the x bias), v = frac of
// the coordinate across it (UY). Fitted directly to measured-minus-true
// positions pooled over calibration runs taken at several UY.
//
// Why: with a threshold and saturation the pixels that enter the centre of
// gravity depend on where the star sits in y, so the x S-curve changes with
// UY (docs/physics.md section 3); a 1-D model of UX averages over that. A 1-D
// model is the special case Kv = 0.
//
// Parameters (Fourier2dParams)
// | name         | default | meaning                                           |
// |--------------|---------|---------------------------------------------------|
// | harmonics_u  | 3       | Ku, harmonics along the axis                      |
// | harmonics_v  | 1       | Kv, harmonics across (needs >= 2Kv+1 distinct UY) |
// | weighted     | false   | weights 1/std_error^2                             |
// (2Ku+1)(2Kv+1) coefficients; periodic in both, so no clamping is needed.
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/fit.h"

#include <memory>
#include <span>
#include <vector>

namespace starsim::analysis {

struct Fourier2dParams {
  int harmonics_u = 3;
  int harmonics_v = 1;
  bool weighted = false;
  void validate() const;  // throws ParamError("harmonics_u"/"harmonics_v", ...)
};

class Fourier2dModel final : public CompensationModel {
 public:
  // coef is row-major: coef[a * (2Kv+1) + b] multiplies f_a(u) g_b(v).
  Fourier2dModel(Axis axis, int harmonics_u, int harmonics_v, std::vector<double> coef,
                 FitStats stats);

  std::string method() const override { return "fourier2d"; }
  Domain domain() const override { return Domain::Position; }
  double evaluate(double u, double v = 0.0) const override;
  nlohmann::json parameters_json() const override;
  bool uses_across() const override { return true; }

  int harmonics_u() const { return bu_.order; }
  int harmonics_v() const { return bv_.order; }
  const std::vector<double>& coefficients() const { return coef_; }

 private:
  Basis1D bu_, bv_;
  std::vector<double> coef_;
};

// Fit to runs with truth and `across` (ParamError otherwise, or when the UY
// values of the runs do not determine Kv harmonics).
std::shared_ptr<const Fourier2dModel> fit_fourier2d(std::span<const AxisSeries> runs,
                                                    const Fourier2dParams& p);

}  // namespace starsim::analysis
