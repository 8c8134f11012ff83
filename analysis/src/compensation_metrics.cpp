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

double s_curve_amplitude(std::span<const double> u, std::span<const double> e) {
  const std::size_t n = std::min(u.size(), e.size());
  if (n < 4) return std::numeric_limits<double>::quiet_NaN();
  // Normal equations of the 3-parameter fit, solved by Cramer's rule.
  double A[3][3] = {}, b[3] = {};
  for (std::size_t i = 0; i < n; ++i) {
    const double f[3] = {1.0, std::sin(2 * M_PI * u[i]), std::cos(2 * M_PI * u[i])};
    for (int r = 0; r < 3; ++r) {
      b[r] += f[r] * e[i];
      for (int c = 0; c < 3; ++c) A[r][c] += f[r] * f[c];
    }
  }
  auto det3 = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double d = det3(A);
  if (!(std::abs(d) > 1e-9 * double(n) * double(n) * double(n))) return std::numeric_limits<double>::quiet_NaN();
  double coef[3];
  for (int k = 0; k < 3; ++k) {
    double M[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M[r][c] = c == k ? b[r] : A[r][c];
    coef[k] = det3(M) / d;
  }
  return std::hypot(coef[1], coef[2]);
}

}  // namespace starsim::analysis
