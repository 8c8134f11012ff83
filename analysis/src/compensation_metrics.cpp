// Figures of merit (compensation_metrics.h): the seed's std(DX) before and
// after (Hu 2017 Eq. 11, section 3) and the position errors against truth.
#include "starsim/analysis/compensation_metrics.h"

#include "starsim/core/error.h"

#include <algorithm>
#include <cmath>

namespace starsim::analysis {

namespace {

struct ErrStats {
  double rms, mean, max_abs;
};

ErrStats error_stats(const std::vector<double>& e) {
  double ss = 0.0, sum = 0.0, mx = 0.0;
  for (double v : e) {
    ss += v * v;
    sum += v;
    mx = std::max(mx, std::abs(v));
  }
  const double n = double(e.size());
  return {std::sqrt(ss / n), sum / n, mx};
}

// std of DX recomputed (Eq. 6-7) from a position series.
double std_dx_of(const std::vector<double>& x) {
  std::vector<double> dx(x.size() - 1);
  for (std::size_t i = 0; i + 1 < x.size(); ++i) dx[i] = x[i + 1] - x[i];
  return sample_std(dx);  // std(DX) = std(dx): DX is dx minus a constant
}

void fill_before(const AxisSeries& run, RunMetrics& m) {
  m.step.std_before = sample_std(run.DX);
  if (run.has_truth()) {
    const ErrStats b = error_stats(run.error);
    m.position.rms_before = b.rms;
    m.position.mean_before = b.mean;
    m.position.max_abs_before = b.max_abs;
  }
}

}  // namespace

RunMetrics uncorrected_metrics(const AxisSeries& run) {
  RunMetrics m;
  fill_before(run, m);
  return m;
}

RunMetrics evaluate(const CompensationModel& model, const AxisSeries& run) {
  if (model.axis() != run.axis)
    throw ParamError("axis", std::string("model is for axis ") + axis_name(model.axis()) +
                                 ", run is along " + axis_name(run.axis));
  RunMetrics m;
  fill_before(run, m);
  if (model.domain() == Domain::Step) {
    // dx_c = dx_r - DX, dx_r = P(UX_i): Eq. 11 of Hu 2017.
    std::vector<double> dxc(run.steps());
    for (std::size_t i = 0; i < dxc.size(); ++i) dxc[i] = model.evaluate(run.ux[i]) - run.DX[i];
    m.step.std_after = sample_std(dxc);
  } else {
    const std::vector<double> xc = corrected_positions(model, run);
    m.step.std_after = std_dx_of(xc);
    if (run.has_truth()) {
      std::vector<double> e(xc.size());
      for (std::size_t i = 0; i < e.size(); ++i) e[i] = xc[i] - run.truth[i];
      const ErrStats a = error_stats(e);
      m.position.available = true;
      m.position.rms_after = a.rms;
      m.position.mean_after = a.mean;
      m.position.max_abs_after = a.max_abs;
      m.position.improvement = 1.0 - a.rms / m.position.rms_before;
    }
  }
  m.step.improvement = 1.0 - m.step.std_after / m.step.std_before;
  return m;
}

nlohmann::json to_json(const RunMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  nlohmann::json j;
  j["step"] = {{"std_dx_before_px", num(m.step.std_before)},
               {"std_dx_after_px", num(m.step.std_after)},
               {"improvement", num(m.step.improvement)}};
  j["position"] = {{"available", m.position.available},
                   {"rms_before_px", num(m.position.rms_before)},
                   {"rms_after_px", num(m.position.rms_after)},
                   {"mean_before_px", num(m.position.mean_before)},
                   {"mean_after_px", num(m.position.mean_after)},
                   {"max_abs_before_px", num(m.position.max_abs_before)},
                   {"max_abs_after_px", num(m.position.max_abs_after)},
                   {"improvement", num(m.position.improvement)}};
  return j;
}

}  // namespace starsim::analysis
