// Position bias from integrating a step-domain fit (compensation_integrated.h).
#include "starsim/analysis/compensation_integrated.h"

#include "compensation_detail.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"

#include <algorithm>
#include <cmath>

namespace starsim::analysis {

namespace {
// The "measured" form needs the predicted local step h + P(u) to be at least
// this fraction of h; below it the slope P/(h+P) is a near-pole and the
// correction is ill-posed (the centroid hardly moves while the star does).
constexpr double kMinLocalStep = 0.02;
// 4-point Gauss-Legendre rule on [-1, 1] (Abramowitz & Stegun 25.4.30).
constexpr double kGlX[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                            0.8611363115940526};
constexpr double kGlW[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                            0.3478548451374538};
}  // namespace

void IntegrationParams::validate() const {
  require(form == "measured" || form == "linear", "form",
          "must be \"measured\" or \"linear\", got \"" + form + "\"");
  require(constant == "zero_mean" || constant == "calibration", "constant",
          "must be \"zero_mean\" or \"calibration\", got \"" + constant + "\"");
  require(std::isfinite(step_px), "step_px", "must be finite");
  // 65536 cells: far finer than any fit resolves, and a model loads in < 0.1 s.
  require(table_size >= 16 && table_size <= (1 << 16), "table_size",
          "must be in 16..65536, got " + std::to_string(table_size));
}

IntegratedModel::IntegratedModel(std::shared_ptr<const SeriesModel> step_model, double step_px,
                                 std::string form, int table_size, double offset_px,
                                 std::string constant_rule)
    : CompensationModel(step_model ? step_model->axis() : Axis::X,
                        step_model ? step_model->stats() : FitStats{}),
      step_(std::move(step_model)),
      h_(step_px),
      form_(std::move(form)),
      rule_(std::move(constant_rule)),
      n_(table_size),
      offset_(offset_px) {
  if (!step_) throw ParamError("step_model", "missing");
  if (step_->domain() != Domain::Step)
    throw ParamError("step_model", "must be a step-domain model, got a position-domain '" +
                                       step_->method() + "'");
  IntegrationParams p;
  p.form = form_;
  p.constant = rule_;
  p.step_px = h_;
  p.table_size = n_;
  p.validate();
  require(std::isfinite(h_) && std::abs(h_) >= 1e-9, "step_px",
          "step must be finite and non-zero, got " + detail::num(h_) + " px");
  require(std::isfinite(offset_), "offset_px", "must be finite");
  stats_.step_px = h_;

  const Basis1D& B = step_->basis();
  const double* c = step_->coefficients().data();
  const bool measured = form_ == "measured";
  // P(u), checked for the "measured" form: the local step h + P must keep
  // the sign of h and at least kMinLocalStep of its size.
  auto P_at = [&](double u) {
    const double P = B.value(c, u);
    if (measured && !((h_ + P) / h_ >= kMinLocalStep))
      throw ParamError("form", "the step-domain fit predicts a local step h + P(u) = " +
                                   detail::num(h_ + P) + " px at UX = " + detail::num(u) +
                                   " (h = " + detail::num(h_) +
                                   " px): the centroid would stall or move backwards; use "
                                   "form \"linear\" or a position-domain fit");
    return P;
  };
  // Per cell: integrals of P/D and 1/D, D = h + P ("measured") or h ("linear").
  const double d = 1.0 / double(n_);
  std::vector<double> a(static_cast<std::size_t>(n_)), b(static_cast<std::size_t>(n_));
  double J0 = 0.0, J1 = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double mid = (double(j) + 0.5) * d;
    double ca = 0.0, cb = 0.0;
    for (int q = 0; q < 4; ++q) {
      const double P = P_at(mid + 0.5 * d * kGlX[q]);
      const double D = measured ? h_ + P : h_;
      ca += kGlW[q] * P / D;
      cb += kGlW[q] / D;
    }
    a[std::size_t(j)] = 0.5 * d * ca;
    b[std::size_t(j)] = 0.5 * d * cb;
    J0 += a[std::size_t(j)];
    J1 += b[std::size_t(j)];
  }
  closure_ = J0;
  // delta: the step bias mean(dx) - h_true that makes eps periodic (header).
  delta_ = -J0 / J1;
  const double ht = h_ - delta_;
  // eps(u) = int_0^u (P + delta)/D - shift(u), shift = (h_t/2) ln((h+P)/h_t) or
  // (P + delta)/2; u = 1 uses P's left limit (the polynomial's end value).
  table_.assign(std::size_t(n_) + 1, 0.0);
  double cum = 0.0;
  for (int j = 0; j <= n_; ++j) {
    if (j > 0) cum += a[std::size_t(j) - 1] + delta_ * b[std::size_t(j) - 1];
    const double P = P_at(double(j) * d);
    const double shift = measured ? 0.5 * ht * std::log((h_ + P) / ht) : 0.5 * (P + delta_);
    table_[std::size_t(j)] = cum - shift;
  }
  // Zero mean over one period (the exact integral of the interpolant).
  double mean = 0.0;
  for (int j = 0; j < n_; ++j) mean += 0.5 * (table_[std::size_t(j)] + table_[std::size_t(j) + 1]);
  mean *= d;
  for (double& t : table_) t -= mean;
}

double IntegratedModel::evaluate(double u, double /*v*/) const {
  const double pos = subpixel(u) * double(n_);
  const int j = std::min(int(pos), n_ - 1);
  const double f = pos - double(j);
  return offset_ + table_[std::size_t(j)] + f * (table_[std::size_t(j) + 1] - table_[std::size_t(j)]);
}

nlohmann::json IntegratedModel::parameters_json() const {
  nlohmann::json j;
  j["step_model"] = to_json(*step_);
  j["step_px"] = h_;
  j["form"] = form_;
  j["constant"] = rule_;
  j["offset_px"] = offset_;
  j["table_size"] = n_;
  j["closure_px"] = closure_;
  j["step_bias_px"] = delta_;
  j["formula"] = form_ == "measured"
                     ? "eps(u) = int_0^u (P+delta)/(h+P) - ((h-delta)/2) ln((h+P)/(h-delta)) "
                       "+ offset (zero-mean table)"
                     : "eps(u) = int_0^u (P+delta)/h - (P+delta)/2 + offset (zero-mean table)";
  return j;
}

std::shared_ptr<const IntegratedModel> integrate_step_model(
    std::shared_ptr<const SeriesModel> step_model, const IntegrationParams& p,
    const AxisSeries* calibration) {
  p.validate();
  if (!step_model) throw ParamError("step_model", "missing");
  const double h = p.step_px != 0.0 ? p.step_px : step_model->stats().step_px;
  auto zero = std::make_shared<const IntegratedModel>(step_model, h, p.form, p.table_size, 0.0,
                                                      p.constant);
  if (p.constant == "zero_mean") return zero;
  if (!calibration || !calibration->has_truth())
    throw ParamError("constant", "rule \"calibration\" needs a calibration run with truth");
  if (calibration->axis != step_model->axis())
    throw ParamError("axis", "calibration run and step model are for different axes");
  // c = mean(e_i - eps0(UX_i)) makes the corrected calibration errors zero-mean.
  double sum = 0.0;
  for (std::size_t i = 0; i < calibration->positions(); ++i)
    sum += calibration->error[i] - zero->evaluate(calibration->ux[i]);
  const double c = sum / double(calibration->positions());
  return std::make_shared<const IntegratedModel>(step_model, h, p.form, p.table_size, c,
                                                 p.constant);
}

}  // namespace starsim::analysis
