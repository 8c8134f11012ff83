// The compensation study (microstep_study.h): measure, fit, evaluate.
#include "starsim/experiments/microstep_study.h"

#include <filesystem>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <sstream>

#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/optics/camera.h"
#include "text_util.h"

namespace starsim::experiments {

namespace {

using analysis::Axis;

std::string axis_str(Axis a) { return analysis::axis_name(a); }

// Distinct sub-pixel start coordinates of a run's steps (to 1e-6 px).
std::size_t distinct_ux(const analysis::AxisSeries& r) {
  std::set<long long> u;
  for (double v : r.step_ux()) u.insert(std::llround(v * 1e6));
  return u.size();
}

// An analysis ParamError as a one-line InputError about a scenario key. When
// the reference run itself cannot support the fit (its centroid barely moves:
// a saturated or pixel-locked star), the data are blamed, not the model.
[[noreturn]] void fit_error(const MicrostepScenario& s, const ParamError& e, const std::string& what,
                            const StudyRun* ref = nullptr, const analysis::AxisSeries* series = nullptr) {
  if (ref && series) {
    const std::size_t n = distinct_ux(*series), frames = series->positions() * std::size_t(s.microstep.frames_per_position);
    const int needed = s.compensation.order + 1;
    // Blame the data when the centroid stalls (far fewer distinct values than
    // steps); with enough distinct values the order is too high for the run.
    if (n < std::size_t(needed) && 2 * n < series->steps() && ref->measured.spec.frames_csv.empty()) {
      const std::string key = ref->measured.saturated_frames * 2 > int(frames) ? s.microstep.brightness_key
                                                                             : std::string("centroid.method");
      throw InputError(s.base.file + ": key '" + key + "': " + what + ": the centroid takes only " +
                       std::to_string(n) + " distinct sub-pixel values over " + std::to_string(series->steps()) +
                       " steps (" + std::to_string(ref->measured.saturated_frames) + " of " + std::to_string(frames) +
                       " frames saturated), fewer than the " + std::to_string(needed) +
                       " a fit needs: the star image does not respond to sub-pixel motion");
    }
  }
  const std::string k = e.key();
  const std::string key = k == "order" || k == "harmonics" || k == "harmonics_u" || k == "harmonics_v" || k == "form"
                              ? "compensation." + k
                              : "compensation.methods";
  throw InputError(s.base.file + ": key '" + key + "': " + what + ": " + e.reason());
}

analysis::SeriesFitParams series(const std::string& method, const CompensationSettings& c) {
  analysis::SeriesFitParams p;
  p.method = method;
  p.order = c.order;
  p.harmonics = c.harmonics;
  return p;
}

AxisModels fit_axis(const MicrostepScenario& s, const std::vector<StudyRun>& runs, Axis axis,
                    const std::string& reference) {
  const CompensationSettings& c = s.compensation;
  AxisModels m;
  m.axis = axis;
  m.reference = reference;
  const StudyRun* ref = nullptr;
  for (const auto& r : runs)
    if (r.measured.spec.name == reference) ref = &r;
  const analysis::AxisSeries& R = *ref->axis(axis);
  const std::string what = "fitting run '" + reference + "' (" + axis_str(axis) + ")";
  std::shared_ptr<const analysis::SeriesModel> poly;
  try {
    for (const char* method : {"polynomial", "sine", "fourier"}) {
      if (!c.wants(method) && !(std::string(method) == "polynomial" && c.wants("integrated"))) continue;
      auto model = analysis::fit_step_model(R, series(method, c));
      if (std::string(method) == "polynomial") poly = model;
      if (c.wants(method)) m.models[method] = model;
    }
    if (c.wants("position")) m.models["position"] = analysis::fit_position_model(R, series("fourier", c));
  } catch (const ParamError& e) {
    fit_error(s, e, what, ref, &R);
  }
  if (c.wants("integrated")) {
    analysis::IntegrationParams ip;
    ip.form = c.form;
    ip.constant = "calibration";  // c from the reference run's truth (the lab's commanded angles)
    try {
      m.models["integrated"] = analysis::integrate_step_model(poly, ip, &R);
    } catch (const ParamError& e) {
      if (e.key() != "form" || ip.form == "linear") fit_error(s, e, what + ", integrating the polynomial");
      m.notes.push_back("integrated (" + axis_str(axis) + "): the form \"" + ip.form +
                        "\" was rejected (" + e.reason() + "); used form \"linear\" instead");
      ip.form = "linear";
      try {
        m.models["integrated"] = analysis::integrate_step_model(poly, ip, &R);
      } catch (const ParamError& e2) {
        fit_error(s, e2, what + ", integrating the polynomial (linear form)");
      }
    }
  }
  if (c.wants("fourier2d")) {
    std::vector<analysis::AxisSeries> cal;
    for (const auto& r : runs) {
      const RunAxes a = run_axes(r.measured.spec);
      const bool pure = axis == Axis::X ? (a.x && !a.y) : (a.y && !a.x);
      if (r.measured.spec.role == RunRole::Calibration && pure) {
        cal.push_back(*r.axis(axis));
        m.calibration_runs.push_back(r.measured.spec.name);
      }
    }
    analysis::Fourier2dParams fp;
    fp.harmonics_u = c.harmonics_u;
    fp.harmonics_v = c.harmonics_v;
    try {
      m.models["fourier2d"] = analysis::fit_fourier2d(cal, fp);
    } catch (const ParamError& e) {  // the calibration data cannot support the 2-D model: say so
      m.calibration_runs.clear();
      m.notes.push_back("fourier2d (" + axis_str(axis) + ") not fitted: " + e.reason() +
                        " (add calibration runs at more sub-pixel offsets across the motion)");
    }
  }
  return m;
}

double err_std(const std::vector<double>& x, const std::vector<double>& truth) {
  std::vector<double> e(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) e[i] = x[i] - truth[i];
  return analysis::sample_std(e);
}

}  // namespace

std::string method_label(const std::string& m, const CompensationSettings& c) {
  if (m == "none") return "none";
  if (m == "polynomial") return "polynomial (seed, order " + std::to_string(c.order) + ")";
  if (m == "sine") return "sine (Wei 2013)";
  if (m == "fourier") return "Fourier K=" + std::to_string(c.harmonics);
  if (m == "integrated") return "integrated polynomial";
  if (m == "position") return "position fit (Fourier K=" + std::to_string(c.harmonics) + ")";
  if (m == "fourier2d")
    return "2-D (UX,UY) K=" + std::to_string(c.harmonics_u) + "x" + std::to_string(c.harmonics_v) + " (ours)";
  if (m == "model") return "model " + std::filesystem::path(c.model_file).filename().string();
  return m;
}

std::string verdict(double before, double after) {
  if (!std::isfinite(before) || !std::isfinite(after)) return "-";
  const double r = after / before;
  return r < 0.98 ? "helps" : r > 1.02 ? "hurts" : "no change";
}

std::vector<Finding> microstep_findings(const MicrostepResults& r) {
  using detail::fixed;
  using detail::percent;
  const MicrostepScenario& s = r.scenario;
  std::vector<Finding> out;
  std::ostringstream o;
  auto add = [&](const char* kind, const std::string& run, const std::string& axis) {
    out.push_back({kind, run, axis, o.str()});
    o.str("");
  };
  // Pixel locking at the reference, and the seed's metric against the true error.
  for (const AxisModels* am : {r.models(Axis::X), r.models(Axis::Y)}) {
    if (!am || am->reference.empty()) continue;  // only a user's model on this axis
    const std::string a = axis_str(am->axis);
    const analysis::AxisSeries* ref = r.find(am->reference)->axis(am->axis);
    int locked = 0;
    for (double d : ref->dx) locked += std::abs(d) < 0.2 * std::abs(ref->mean_dx);
    if (locked > 0) {
      o << am->reference << " (" << a << "): " << percent(double(locked) / double(ref->steps()))
        << " of the steps move the centroid by less than 20% of the mean step: it is locked to a pixel there. "
        << "While locked the measured coordinate says nothing about where the star is, so no correction "
        << (am->axis == Axis::X ? "x - e(UX)" : "y - e(UY)")
        << " of single centroids can remove that part of the error; a cut in std(DX) overstates what "
           "the correction does to the position.";
      add("locking", am->reference, a);
    }
    const MethodResult* p = r.result(am->reference, am->axis, "polynomial");
    const MethodResult* i = r.result(am->reference, am->axis, "integrated");
    if (p && i && i->metrics.position.available) {
      o << am->reference << " (" << a << "): the seed's metric improves by " << percent(p->metrics.step.improvement)
        << " with the polynomial, the true RMS position error by " << percent(i->metrics.position.improvement)
        << " with the same polynomial integrated into a position correction (σ " << fixed(i->err_std_before)
        << " → " << fixed(i->err_std_after) << " px).";
      add("metric_vs_truth", am->reference, a);
    }
  }
  // Best method per evaluation run and metric, and the methods that hurt.
  for (const auto& run : r.runs) {
    if (run.measured.spec.role != RunRole::Evaluation) continue;
    for (Axis ax : {Axis::X, Axis::Y}) {
      if (!run.axis(ax)) continue;
      const MethodResult *best_step = nullptr, *best_pos = nullptr;
      std::vector<std::string> hurt;
      for (const auto& m : r.results) {
        if (m.run != run.measured.spec.name || m.axis != ax || m.method == "none") continue;
        if (!best_step || m.metrics.step.std_after < best_step->metrics.step.std_after) best_step = &m;
        if (m.metrics.position.available &&
            (!best_pos || m.metrics.position.rms_after < best_pos->metrics.position.rms_after))
          best_pos = &m;
        if (m.verdict_step == "hurts" || m.verdict_rms == "hurts") hurt.push_back(m.method);
      }
      if (!best_step) continue;
      o << run.measured.spec.name << " (" << axis_str(ax) << "): best seed metric "
        << method_label(best_step->method, s.compensation) << " (" << fixed(best_step->metrics.step.std_after) << " px)";
      if (best_pos)
        o << ", best RMS error " << method_label(best_pos->method, s.compensation) << " ("
          << fixed(best_pos->metrics.position.rms_after) << " px, before " << fixed(best_pos->metrics.position.rms_before) << ")";
      if (!hurt.empty()) {
        o << "; hurts in at least one metric:";
        for (const auto& h : hurt) o << " " << h;
      }
      o << ".";
      add("best", run.measured.spec.name, axis_str(ax));
    }
  }
  // Step-domain formulas are tied to the step they were fitted at (DX ~ step e').
  for (const auto& run : r.runs) {
    for (Axis ax : {Axis::X, Axis::Y}) {
      const analysis::AxisSeries* sr = run.axis(ax);
      const AxisModels* am = r.models(ax);
      if (!sr || !am || am->reference.empty() || run.measured.spec.name == am->reference) continue;
      const analysis::AxisSeries* ref = r.find(am->reference)->axis(ax);
      const double ratio = sr->mean_dx / ref->mean_dx;
      if (std::abs(ratio - 1) > 0.1) {
        o << run.measured.spec.name << " (" << axis_str(ax) << "): its step is " << fixed(sr->mean_dx) << " px, "
          << fixed(ratio, 2) << " x the reference's " << fixed(ref->mean_dx)
          << " px; a step-domain formula predicts DX at the reference's step (DX ~ step x e'(UX)), so here its "
          << "prediction is off by about a factor " << fixed(1 / ratio, 2) << " (the seed applies it unchanged).";
        add("step_mismatch", run.measured.spec.name, axis_str(ax));
      }
    }
  }
  // Noise floor from the turntable.
  const optics::Camera cam = s.base.camera_model();
  const double tt = std::sqrt(2.0) * s.microstep.turntable_error_arcsec / cam.plate_scale(0, 0).radial_arcsec_per_px;
  o << "Floor of std(DX) from the turntable error alone: sqrt(2) x " << fixed(s.microstep.turntable_error_arcsec, 2)
    << "\" = " << fixed(tt) << " px on axis; no compensation can go below it.";
  add("turntable_floor", "", "");
  const auto& d = s.base.detector.response;
  if (d.placement == detector::FillPlacement::InsensitiveLeft || d.placement == detector::FillPlacement::InsensitiveRight) {
    if (const MethodResult* n = r.result(s.compensation.reference_x, Axis::X, "none")) {
      o << "Mean x error at " << s.compensation.reference_x << ": " << fixed(n->metrics.position.mean_before)
        << " px. The insensitive strip puts each pixel's response centre " << fixed((1 - d.fill_x) / 2, 3)
        << " px off its geometric centre, and Eq. 1 uses the geometric centres, so the centroid sits on the "
           "insensitive side of the light centre (-(1 - fill_x)/2 for a strip on the left).";
      add("strip_offset", s.compensation.reference_x, "x");
    }
  }
  return out;
}

const StudyRun* MicrostepResults::find(const std::string& run) const {
  for (const auto& r : runs)
    if (r.measured.spec.name == run) return &r;
  return nullptr;
}

const MethodResult* MicrostepResults::result(const std::string& run, Axis a, const std::string& method) const {
  for (const auto& r : results)
    if (r.run == run && r.axis == a && r.method == method) return &r;
  return nullptr;
}

MicrostepExperiment::MicrostepExperiment(MicrostepScenario s, Monitor monitor)
    : s_(std::move(s)), monitor_(std::move(monitor)) {}

std::vector<std::string> MicrostepExperiment::plan() const {
  std::vector<std::string> names;
  for (const auto& r : s_.runs) names.push_back(r.name);
  return names;
}

std::uint64_t MicrostepExperiment::positions_to_simulate() const {
  std::uint64_t total = 0;
  for (const auto& run : s_.runs) total += run.frames_csv.empty() ? std::uint64_t(s_.microstep.positions) : 0;
  return total;
}

MeasuredRun MicrostepExperiment::run(std::size_t task) const {
  const std::uint64_t total = positions_to_simulate();
  const PositionTick tick = [&] { monitor_.progress("positions", done_->fetch_add(1) + 1, total); };
  return measure_run(s_, s_.runs[task], tick);
}

MicrostepResults MicrostepExperiment::reduce(std::vector<MeasuredRun> measured) const {
  const MicrostepScenario& s = s_;
  MicrostepResults out;
  out.scenario = s;
  out.runs.resize(measured.size());
  for (std::size_t i = 0; i < measured.size(); ++i) out.runs[i].measured = std::move(measured[i]);
  for (auto& r : out.runs) {
    const RunAxes a = run_axes(r.measured.spec);
    try {
      if (a.x) r.x = analysis::analyse(r.measured.axis_run(Axis::X));
      if (a.y) r.y = analysis::analyse(r.measured.axis_run(Axis::Y));
    } catch (const ParamError& e) {
      throw InputError(s.base.file + ": run '" + r.measured.spec.name + "' (" + r.measured.source +
                       "): " + e.reason());
    }
  }
  if (!s.compensation.reference_x.empty()) out.x_models = fit_axis(s, out.runs, Axis::X, s.compensation.reference_x);
  if (!s.compensation.reference_y.empty()) out.y_models = fit_axis(s, out.runs, Axis::Y, s.compensation.reference_y);
  // A user's model (compensation.model): evaluated as method "model", never refitted.
  for (Axis a : {Axis::X, Axis::Y}) {
    const analysis::ModelPtr& m = a == Axis::X ? s.compensation.model_x : s.compensation.model_y;
    if (!m) continue;
    auto& am = a == Axis::X ? out.x_models : out.y_models;
    if (!am) {
      am.emplace();
      am->axis = a;
    }
    am->models["model"] = m;
  }

  for (const auto& r : out.runs) {
    for (Axis axis : {Axis::X, Axis::Y}) {
      const analysis::AxisSeries* series = r.axis(axis);
      if (!series) continue;
      MethodResult none;
      none.run = r.measured.spec.name;
      none.axis = axis;
      none.method = "none";
      none.domain = "-";
      none.metrics = analysis::uncorrected_metrics(*series);
      none.err_std_before = err_std(series->x, series->truth);
      out.results.push_back(none);
      const AxisModels* models = out.models(axis);
      if (!models) continue;
      for (const std::string& method : s.compensation.methods) {
        const auto it = models->models.find(method);
        if (it == models->models.end()) continue;
        MethodResult mr = none;
        mr.method = method;
        mr.domain = analysis::domain_name(it->second->domain());
        mr.metrics = analysis::evaluate(*it->second, *series);
        if (it->second->domain() == analysis::Domain::Position)
          mr.err_std_after = err_std(analysis::corrected_positions(*it->second, *series), series->truth);
        mr.verdict_step = verdict(mr.metrics.step.std_before, mr.metrics.step.std_after);
        if (mr.metrics.position.available) {
          mr.verdict_rms = verdict(mr.metrics.position.rms_before, mr.metrics.position.rms_after);
          mr.verdict_sigma = verdict(mr.err_std_before, mr.err_std_after);
        }
        out.results.push_back(mr);
      }
    }
  }
  out.findings = microstep_findings(out);
  return out;
}

MicrostepResults compute_microstep(const MicrostepScenario& s, const Monitor& monitor) {
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& run : s.runs)
    if (run.frames_csv.empty())
      // Below 1e-6 of the flux the loss is the quadrature's rounding, not the
      // window (the message shows 3 decimals of a percent).
      if (const double kept = run_flux_kept(s, run); 1.0 - kept > std::max(2.0 * s.base.render.flux_eps, 1e-6))
        monitor.warning(s.base.file + ": run '" + run.name + "': " + detail::fixed(100.0 * (1.0 - kept), 3) +
                        "% of the star's flux falls outside its rendered window (microstep.window_px = " +
                        std::to_string(s.microstep.window_px) + ", render.max_radius_px = " +
                        std::to_string(s.base.render.max_radius_px) + ")");
  const MicrostepExperiment e(s, monitor);
  if (const std::uint64_t total = e.positions_to_simulate()) monitor.progress("positions", 0, total);
  std::vector<MeasuredRun> runs = run_tasks(e);
  const auto t1 = std::chrono::steady_clock::now();
  MicrostepResults out = e.reduce(std::move(runs));
  const auto t2 = std::chrono::steady_clock::now();
  out.seconds_measure = std::chrono::duration<double>(t1 - t0).count();
  out.seconds_fit = std::chrono::duration<double>(t2 - t1).count();
  return out;
}

static_assert(Experiment<MicrostepExperiment>);

}  // namespace starsim::experiments
