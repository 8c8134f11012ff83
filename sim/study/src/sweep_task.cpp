// One sweep task: a micro-step experiment and its metrics (sweep_run.h).
#include <cmath>
#include <limits>
#include <mutex>
#include <set>

#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/crb.h"
#include "starsim/core/error.h"
#include "starsim/optics/gaussian.h"
#include "starsim/study/sweep_run.h"

namespace starsim::study {

namespace {

using analysis::Axis;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<Column> task_columns() {
  return {{"run", "", ColumnType::Text},           {"axis", "", ColumnType::Text},
          {"method", "", ColumnType::Text},        {"std_dx", "px", ColumnType::Real},
          {"rms_error", "px", ColumnType::Real},   {"sigma_error", "px", ColumnType::Real},
          {"s_curve", "px", ColumnType::Real},     {"locked_fraction", "", ColumnType::Real},
          {"scatter", "px", ColumnType::Real},     {"crb", "px", ColumnType::Real},
          {"scatter_over_crb", "", ColumnType::Real}};
}

// Frame-to-frame scatter of the centroid along an axis: sqrt(mean(n sigma_mean^2)).
double scatter(const experiments::MeasuredRun& m, Axis a) {
  double s = 0;
  int k = 0;
  for (const auto& p : m.positions) {
    if (p.frames_ok < 2) continue;
    const double se = a == Axis::X ? p.stderr_x : p.stderr_y;
    s += se * se * p.frames_ok;
    ++k;
  }
  return k ? std::sqrt(s / k) : kNaN;
}

// RMS over the run's positions of the Cramer-Rao bound (Gaussian PSFs only).
double crb(const experiments::MicrostepScenario& s, const experiments::MeasuredRun& m, Axis a) {
  if (!m.spec.frames_csv.empty()) return kNaN;
  const auto psf = experiments::run_psf_model(s, m.spec);
  const auto* g = dynamic_cast<const optics::GaussianPsf*>(psf.get());
  if (!g || !g->axis_aligned() || g->params().sigma_x_px != g->params().sigma_y_px) return kNaN;
  const auto& d = s.base.detector;
  analysis::CrbParams p;
  p.flux_e = s.microstep.electrons;
  p.sigma_px = g->params().sigma_x_px;
  p.background_e = (d.noise.background_e_per_px_s + d.dark.mean_rate_e_per_s()) * s.base.exposure_s;
  p.read_noise_e = d.noise.read_noise_e;
  const auto ap = d.response.aperture();
  p.aperture_x_lo = ap.x_lo, p.aperture_x_hi = ap.x_hi, p.aperture_y_lo = ap.y_lo, p.aperture_y_hi = ap.y_hi;
  double s2 = 0;
  for (const auto& pos : m.positions) {
    p.x_px = pos.true_x;
    p.y_px = pos.true_y;
    const auto r = analysis::cramer_rao_bound(p);
    const double v = a == Axis::X ? r.sigma_x_px : r.sigma_y_px;
    s2 += v * v;
  }
  return m.positions.empty() ? kNaN : std::sqrt(s2 / double(m.positions.size()));
}

}  // namespace

const std::vector<std::string>& task_metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    const auto cols = task_columns();
    for (std::size_t c = 3; c < cols.size(); ++c) n.push_back(cols[c].name);  // after run, axis, method
    return n;
  }();
  return names;
}

nlohmann::json to_json(const TaskResult& r) { return {{"metrics", r.metrics.to_json()}, {"notes", r.notes}}; }

TaskResult task_from_json(const nlohmann::json& j, const std::string& what) {
  TaskResult r;
  try {
    r.metrics = Table::from_json(j.at("metrics"), what);
    r.notes = j.at("notes").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(what + ": not a sweep task result: " + e.what());
  }
  return r;
}

Table task_metrics(const experiments::MicrostepScenario& s, const experiments::MicrostepResults& r) {
  Table t("task", task_columns());
  for (const auto& mr : r.results) {
    const experiments::StudyRun* sr = r.find(mr.run);
    const analysis::AxisSeries& series = *sr->axis(mr.axis);
    const bool none = mr.method == "none";
    double std_dx = none ? mr.metrics.step.std_before : mr.metrics.step.std_after;
    double rms = none ? mr.metrics.position.rms_before
                      : (mr.metrics.position.available ? mr.metrics.position.rms_after : kNaN);
    double sigma = none ? mr.err_std_before : mr.err_std_after;
    double amp = kNaN, locked = kNaN, sc = kNaN, bound = kNaN, ratio = kNaN;
    if (none) {
      if (series.has_truth()) amp = analysis::s_curve_amplitude(series.ux, series.error);
      int k = 0;
      for (double dx : series.dx) k += std::abs(dx) < 0.2 * std::abs(series.mean_dx);
      locked = double(k) / double(series.steps());
      sc = scatter(sr->measured, mr.axis);
      bound = crb(s, sr->measured, mr.axis);
      ratio = sc / bound;
    } else if (mr.domain == "position" && series.has_truth()) {
      const auto& model = *r.models(mr.axis)->models.at(mr.method);
      std::vector<double> e = analysis::corrected_positions(model, series);
      for (std::size_t i = 0; i < e.size(); ++i) e[i] -= series.truth[i];
      amp = analysis::s_curve_amplitude(series.ux, e);
    }
    t.add_row({mr.run, std::string(analysis::axis_name(mr.axis)), mr.method, std_dx, rms, sigma, amp, locked, sc,
               bound, ratio});
  }
  return t;
}

TaskResult run_task(const SweepPlan& plan, const SweepTask& task, const Monitor& monitor) {
  if (!plan.points[task.point].loaded) throw std::logic_error("run_task: point not loaded in this partial plan");
  experiments::MicrostepScenario s = plan.points[task.point].scenario;
  s.base.seed = task.seed;
  TaskResult out{Table("task", task_columns()), {}};
  Monitor inner;  // warnings, and progress as the sweep's heartbeat (its on_progress, if any)
  inner.on_warning = monitor.on_warning;
  inner.on_progress = monitor.on_progress;
  experiments::MicrostepResults r;
  try {
    r = experiments::compute_microstep(s, inner);
  } catch (const InputError& e) {
    out.notes.push_back(std::string("no compensation fitted: ") + e.what());
    s.compensation.reference_x.clear();
    s.compensation.reference_y.clear();
    try {
      r = experiments::compute_microstep(s, inner);
    } catch (const InputError& e2) {
      out.notes.back() = std::string("not measured: ") + e2.what();
      return out;
    }
  }
  for (const auto* am : {r.models(Axis::X), r.models(Axis::Y)})
    if (am)
      for (const auto& n : am->notes) out.notes.push_back(n);
  out.metrics = task_metrics(s, r);
  return out;
}

}  // namespace starsim::study
