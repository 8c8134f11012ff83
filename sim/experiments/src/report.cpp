// The micro-step report (microstep_report.h): Table 1 beside the seed,
// true position errors, the transfer study, plots, CSV/JSON, model files.
#include "starsim/experiments/microstep_report.h"

#include <filesystem>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/svg_raster.h"
#include "starsim/io/table.h"
#include "starsim/optics/camera.h"
#include "text_util.h"

namespace starsim::experiments {

namespace {

using analysis::Axis;
using detail::fixed;
using detail::percent;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const char* kColors[] = {"#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};

std::string ax(Axis a) { return analysis::axis_name(a); }

json jnum(double v) { return std::isfinite(v) ? json(v) : json(); }

// "0.0426 (0.0419)": simulated with the seed's figure in brackets.
std::string beside(double sim, double seed, bool pct = false) {
  const std::string a = pct ? percent(sim) : fixed(sim);
  const std::string b = pct ? percent(seed) : fixed(seed);
  return a + " (" + b + ")";
}

std::string arrow(double before, double after) { return fixed(before) + " → " + fixed(after); }

double mean_frac(const std::vector<double>& v) {
  // Circular mean of the sub-pixel coordinates (they may wrap at 0/1).
  double c = 0, s = 0;
  for (double x : v) {
    const double u = analysis::subpixel(x);
    c += std::cos(2 * M_PI * u);
    s += std::sin(2 * M_PI * u);
  }
  return analysis::subpixel(std::atan2(s, c) / (2 * M_PI));
}

// What sets a run apart, for the tables.
std::string describe(const MicrostepScenario& s, const StudyRun& r) {
  const RunSpec& sp = r.measured.spec;
  std::ostringstream o;
  if (sp.field_deg) o << "field (" << fixed((*sp.field_deg)[0], 1) << "°, " << fixed((*sp.field_deg)[1], 1) << "°)";
  else o << "tilt " << fixed(sp.tilt_deg, 0) << "°";
  o << ", dir " << fixed(sp.direction_deg, 0) << "°";
  const RunAxes a = run_axes(sp);
  // Sub-pixel coordinate across the motion: true (measured).
  std::vector<double> tx, ty;
  for (const auto& p : r.measured.positions) {
    tx.push_back(p.true_x);
    ty.push_back(p.true_y);
  }
  if (a.x && !a.y && r.x) o << ", UY " << fixed(mean_frac(ty), 2) << " (measured " << fixed(mean_frac(r.x->across), 2) << ")";
  if (a.y && !a.x && r.y) o << ", UX " << fixed(mean_frac(tx), 2) << " (measured " << fixed(mean_frac(r.y->across), 2) << ")";
  if (sp.step_arcsec) o << ", step " << fixed(*sp.step_arcsec, 3) << "\"";
  if (sp.psf_sigma_px) o << ", PSF σ " << fixed(*sp.psf_sigma_px, 2) << " px";
  else if (s.base.psf.model == scene::PsfModel::Gaussian) o << ", PSF σ " << fixed(s.base.psf.gaussian.sigma_x_px, 2) << " px";
  const auto start = run_start_deg(sp);
  if (s.base.psf.field_dependent && (start[0] != 0.0 || start[1] != 0.0)) o << " + field aberrations";
  int frames = 0;
  for (const auto& p : r.measured.positions) frames += p.frames_ok;
  if (frames > 0) o << ", " << fixed(100.0 * r.measured.saturated_frames / frames, 0) << "% of frames saturated";
  return o.str();
}

std::string centroid_text(const MicrostepScenario& s) {
  const CentroidSettings& c = s.centroid;
  std::ostringstream o;
  o << c.method;
  if (c.threshold == ThresholdRule::Fixed) o << ", threshold M = " << fixed(c.threshold_dn, 1) << " DN";
  else if (c.threshold == ThresholdRule::KSigma) o << ", threshold = background + " << fixed(c.k_sigma, 1) << " sigma (per frame)";
  else o << ", no threshold";
  o << (c.roi_half_px > 0 ? ", ROI " + std::to_string(2 * c.roi_half_px + 1) + " px" : ", whole window");
  return o.str();
}

// ---- Table 1 ---------------------------------------------------------------------

struct Table1Row {
  std::string label, run;
  Axis axis;
  const ReferenceRow* ref;  // the scenario's reference figures for it, or nullptr
  const MethodResult *none, *poly, *sine;
};

std::vector<Table1Row> table1_rows(const MicrostepResults& r) {
  const ReportSettings& rs = r.scenario.report;
  std::vector<Table1Row> rows;
  auto add = [&](const std::string& label, const std::string& run, Axis a, int ref) {
    if (run.empty()) return;
    const MethodResult* n = r.result(run, a, "none");
    if (!n) return;
    const ReferenceRow* f = ref >= 0 && rs.reference[ref] ? &*rs.reference[ref] : nullptr;
    rows.push_back({label, run, a, f, n, r.result(run, a, "polynomial"), r.result(run, a, "sine")});
  };
  add("0° (centre, fitted and applied)", rs.table1_centre, Axis::X, 0);
  add("8° (edge, centre's formula)", rs.table1_edge, Axis::X, 1);
  add("45° trajectory, x part", rs.table1_diagonal, Axis::X, 2);
  add("45° trajectory, y part", rs.table1_diagonal, Axis::Y, -1);  // the reference is of the x part
  return rows;
}

double std_after(const MethodResult* m) { return m ? m->metrics.step.std_after : kNaN; }
double impr(const MethodResult* m) { return m ? m->metrics.step.improvement : kNaN; }

// ---- Markdown ----------------------------------------------------------------------

void markdown_header(std::ostringstream& o, const MicrostepResults& r) {
  const MicrostepScenario& s = r.scenario;
  const optics::Camera cam = s.base.camera_model();
  const double scale = cam.plate_scale(0, 0).radial_arcsec_per_px;
  o << "# Micro-step experiment (Hu 2017 section 3): " << s.base.file << "\n\n";
  o << s.runs.size() << " runs of " << s.microstep.positions << " positions x " << s.microstep.frames_per_position
    << " frames, turntable step " << fixed(s.microstep.step_arcsec, 2) << "\" (" << fixed(s.microstep.step_arcsec / scale)
    << " px on axis at " << fixed(scale, 2) << "\"/px), turntable error " << fixed(s.microstep.turntable_error_arcsec, 2)
    << "\" (1 sigma per axis), " << s.base.detector.sensor.width_px << " x " << s.base.detector.sensor.height_px << " px";
  if (s.base.camera.fov_x_deg) o << ", FOV " << fixed(*s.base.camera.fov_x_deg, 1) << "°";
  o << ", " << s.base.detector.adc.adc_bits << "-bit ADC. Centroid: " << centroid_text(s) << ". Star "
    << fixed(s.microstep.electrons, 0) << " e- per exposure.\n\n";
  o << "Sensor: " << s.base.sensor.summary() << ".\n\n";
}

void markdown_table1(std::ostringstream& o, const MicrostepResults& r) {
  const auto rows = table1_rows(r);
  if (rows.empty()) return;
  const ReportSettings& rs = r.scenario.report;
  bool any = false;
  for (const auto& row : rows) any = any || row.ref;
  o << "## Table 1 of Hu 2017, simulated" << (any ? " (" + rs.reference_name + " in brackets)" : std::string()) << "\n\n";
  o << "std of the pixel-frequency error DX (px), the seed's figure of merit: before, and after the step-domain "
       "formula P(UX) of the reference run (dx_c = P(UX) - DX, Eq. 11).\n\n";
  o << "| row | axis | before | polynomial after | improvement | sine after | improvement |\n";
  o << "|---|---|---|---|---|---|---|\n";
  for (const auto& row : rows) {
    static const ReferenceRow kNone{kNaN, kNaN, kNaN, kNaN, kNaN};
    const ReferenceRow& sd = row.ref ? *row.ref : kNone;
    auto b = [&](double sim, double ref, bool pct) {
      return row.ref ? beside(sim, ref, pct) : (pct ? percent(sim) : fixed(sim)) + (any ? " (-)" : "");
    };
    o << "| " << row.label << " (" << row.run << ") | " << ax(row.axis) << " | "
      << b(row.none->metrics.step.std_before, sd.before, false) << " | " << b(std_after(row.poly), sd.poly_after, false)
      << " | " << b(impr(row.poly), sd.poly_improvement, true) << " | " << b(std_after(row.sine), sd.sine_after, false)
      << " | " << b(impr(row.sine), sd.sine_improvement, true) << " |\n";
  }
  o << "\n";
  // What matches and what does not, in words.
  for (const auto& row : rows) {
    if (!row.ref) continue;
    const ReferenceRow& sd = *row.ref;
    const std::string& name = rs.reference_name;
    const double b = row.none->metrics.step.std_before;
    o << "- " << row.label << ": std(DX) before " << fixed(b) << " px vs the " << name << "'s " << fixed(sd.before) << " ("
      << (b > sd.before ? "+" : "") << fixed(100 * (b / sd.before - 1), 1) << "%)";
    if (row.poly)
      o << "; polynomial improvement " << percent(impr(row.poly)) << " vs " << percent(sd.poly_improvement);
    if (row.sine && std::isfinite(sd.sine_improvement))
      o << ", sine " << percent(impr(row.sine)) << " vs " << percent(sd.sine_improvement) << " ("
        << (impr(row.poly) > impr(row.sine) ? "polynomial better, as in the " + name : "sine better, unlike the " + name)
        << ")";
    o << ".\n";
  }
  if (!rs.reference_note.empty()) o << "\n" << rs.reference_note << "\n";
  o << "\n";
}

void markdown_methods(std::ostringstream& o, const MicrostepResults& r) {
  const MicrostepScenario& s = r.scenario;
  o << "## Both metrics for every method (true position error needs the truth, which the simulator has)\n\n";
  auto ref = [](const std::optional<AxisModels>& m) { return m && !m->reference.empty() ? m->reference : "-"; };
  o << "Models fitted on the reference runs (x: " << ref(r.x_models) << ", y: " << ref(r.y_models) << "); the 2-D model on the calibration runs. "
    << "Verdicts: after/before < 0.98 helps, > 1.02 hurts. RMS error includes the mean offset; σ is the error "
       "with its mean removed (the pixel-periodic part).\n\n";
  o << "| run (what differs) | axis | method | std(DX) before → after | seed metric | RMS err before → after | "
       "true error | σ err before → after |\n";
  o << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& run : r.runs) {
    const RunSpec& sp = run.measured.spec;
    const bool show = sp.role == RunRole::Evaluation || sp.name == s.compensation.reference_x ||
                      sp.name == s.compensation.reference_y;
    if (!show) continue;
    for (Axis a : {Axis::X, Axis::Y}) {
      if (!run.axis(a)) continue;
      bool first = true;
      for (const auto& m : r.results) {
        if (m.run != sp.name || m.axis != a) continue;
        const auto& st = m.metrics.step;
        const auto& po = m.metrics.position;
        const bool step_model = m.domain == "step";
        o << "| " << (first ? sp.name + " (" + describe(s, run) + (sp.role == RunRole::Calibration ? ", in-sample" : "") + ")" : "")
          << " | " << ax(a) << " | " << method_label(m.method, s.compensation) << " | "
          << (m.method == "none" ? fixed(st.std_before) : arrow(st.std_before, st.std_after)) << " | "
          << (m.method == "none" ? "-" : m.verdict_step) << " | "
          << (m.method == "none" ? fixed(po.rms_before) : step_model ? "- (step domain)" : arrow(po.rms_before, po.rms_after))
          << " | " << (m.method == "none" || step_model ? "-" : m.verdict_rms) << " | "
          << (m.method == "none"   ? fixed(m.err_std_before)
              : step_model         ? "-"
                                   : arrow(m.err_std_before, m.err_std_after) + " (" + m.verdict_sigma + ")")
          << " |\n";
        first = false;
      }
    }
  }
  o << "\n";
}

// One line per evaluation run and axis: each method's verdict in both metrics.
void markdown_transfer(std::ostringstream& o, const MicrostepResults& r) {
  const MicrostepScenario& s = r.scenario;
  std::vector<std::string> methods;
  for (const auto& m : s.compensation.methods)
    if ((r.x_models && r.x_models->models.count(m)) || (r.y_models && r.y_models->models.count(m))) methods.push_back(m);
  bool any = false;
  for (const auto& run : r.runs) any = any || run.measured.spec.role == RunRole::Evaluation;
  if (!any || methods.empty()) return;
  o << "## Transfer of the reference runs' formulas: helps or hurts\n\n";
  o << "Each cell, against no correction: the seed's metric std(DX) / the true RMS position error / the true "
       "error with its mean removed (\"-\": a step-domain model does not correct positions). The RMS includes "
       "the constant offset of the insensitive strip, which every position model calibrated against the truth "
       "removes; the third verdict is about the pixel-periodic error alone.\n\n| run (what differs) | axis |";
  for (const auto& m : methods) o << ' ' << method_label(m, s.compensation) << " |";
  o << "\n|---|---|";
  for (std::size_t i = 0; i < methods.size(); ++i) o << "---|";
  o << "\n";
  for (const auto& run : r.runs) {
    if (run.measured.spec.role != RunRole::Evaluation) continue;
    for (Axis a : {Axis::X, Axis::Y}) {
      if (!run.axis(a)) continue;
      o << "| " << run.measured.spec.name << " (" << describe(s, run) << ") | " << ax(a) << " |";
      for (const auto& m : methods) {
        const MethodResult* res = r.result(run.measured.spec.name, a, m);
        if (!res) {
          o << " n/a |";
          continue;
        }
        o << ' ' << res->verdict_step << " / "
          << (res->metrics.position.available ? res->verdict_rms + " / " + res->verdict_sigma : std::string("-")) << " |";
      }
      o << "\n";
    }
  }
  o << "\n";
}

void markdown_findings(std::ostringstream& o, const MicrostepResults& r) {
  o << "## Findings (generated from the numbers above)\n\n";
  for (const auto& f : r.findings) o << "- " << f.text << "\n";
  o << "\n";
}

void markdown_notes(std::ostringstream& o, const MicrostepResults& r) {
  std::vector<std::string> notes;
  for (const AxisModels* am : {r.models(Axis::X), r.models(Axis::Y)}) {
    if (!am) continue;
    for (const auto& n : am->notes) notes.push_back(n);
    if (!am->calibration_runs.empty()) {
      std::string runs;
      for (const auto& c : am->calibration_runs) runs += (runs.empty() ? "" : ", ") + c;
      notes.push_back("fourier2d (" + ax(am->axis) + ") calibrated on " + runs);
    }
  }
  for (const auto& run : r.runs) {
    int failed = 0;
    for (const auto& p : run.measured.positions) failed += p.frames_failed;
    if (failed > 0)
      notes.push_back("run " + run.measured.spec.name + ": " + std::to_string(failed) +
                      " frames gave no centroid and were left out of their position's mean");
    if (run.measured.source != "simulated")
      notes.push_back("run " + run.measured.spec.name + ": frames from " + run.measured.source);
  }
  if (notes.empty()) return;
  o << "## Notes\n\n";
  for (const auto& n : notes) o << "- " << n << "\n";
  o << "\n";
}

// ---- CSV ----------------------------------------------------------------------------

// ---- result tables (io/table.h): written as CSV, and all together as tables.json --------

using io::Cell;
using io::Column;
using io::ColumnType;
using io::Table;

Column text(const char* name) { return {name, "", ColumnType::Text}; }
Column real(const char* name, const char* unit) { return {name, unit, ColumnType::Real}; }
Column integer(const char* name) { return {name, "", ColumnType::Integer}; }

// Per position of a run: px, 0-based, pixel centre at integer; dx_i = x_{i+1} - x_i,
// DX = dx - mean(dx), UX = x - floor(x) (Hu 2017 Eq. 6-8); NaN (empty) where undefined.
Table positions_table(const StudyRun& r) {
  Table t("positions", {integer("position"), real("angle_x_deg", "deg"), real("angle_y_deg", "deg"),
                        real("true_x", "px"), real("true_y", "px"), real("mean_x", "px"), real("mean_y", "px"),
                        real("stderr_x", "px"), real("stderr_y", "px"), integer("frames_ok"), integer("frames_failed"),
                        real("flux", "DN"), real("ux", "px"), real("uy", "px"), real("dx", "px"), real("DX", "px"),
                        real("dy", "px"), real("DY", "px"), real("err_x", "px"), real("err_y", "px")});
  const auto& P = r.measured.positions;
  for (std::size_t i = 0; i < P.size(); ++i) {
    const auto& p = P[i];
    const bool step = i + 1 < P.size();
    t.add_row({std::int64_t(p.position), p.angle_x_deg, p.angle_y_deg, p.true_x, p.true_y, p.mean_x, p.mean_y,
               p.stderr_x, p.stderr_y, std::int64_t(p.frames_ok), std::int64_t(p.frames_failed), p.flux,
               analysis::subpixel(p.mean_x), analysis::subpixel(p.mean_y), r.x && step ? r.x->dx[i] : kNaN,
               r.x && step ? r.x->DX[i] : kNaN, r.y && step ? r.y->dx[i] : kNaN, r.y && step ? r.y->DX[i] : kNaN,
               p.mean_x - p.true_x, p.mean_y - p.true_y});
  }
  return t;
}

std::string fitted_on(const MicrostepResults& r, Axis a, const std::string& method) {
  const AxisModels* m = r.models(a);
  if (!m || method == "none") return "";
  if (method == "model") return std::filesystem::path(r.scenario.compensation.model_file).filename().string();
  if (method != "fourier2d") return m->reference;
  std::string s;
  for (const auto& c : m->calibration_runs) s += (s.empty() ? "" : " ") + c;
  return s;
}

// Every run x axis x method; std(DX) is the seed's metric (Hu 2017 Eq. 11), errors against the truth.
Table metrics_table(const MicrostepResults& r) {
  Table t("metrics", {text("run"), text("role"), text("axis"), text("method"), text("domain"), text("fitted_on"),
                      real("std_dx_before_px", "px"), real("std_dx_after_px", "px"), real("improvement", ""),
                      real("rms_err_before_px", "px"), real("rms_err_after_px", "px"), real("rms_improvement", ""),
                      real("mean_err_before_px", "px"), real("mean_err_after_px", "px"),
                      real("err_std_before_px", "px"), real("err_std_after_px", "px"), text("verdict_std_dx"),
                      text("verdict_rms"), text("verdict_sigma")});
  for (const auto& m : r.results) {
    const StudyRun* run = r.find(m.run);
    const auto& st = m.metrics.step;
    const auto& po = m.metrics.position;
    t.add_row({m.run, std::string(run->measured.spec.role == RunRole::Calibration ? "calibration" : "evaluation"),
               ax(m.axis), m.method, m.domain, fitted_on(r, m.axis, m.method), st.std_before, st.std_after,
               st.improvement, po.rms_before, po.rms_after, po.improvement, po.mean_before, po.mean_after,
               m.err_std_before, m.err_std_after, m.method == "none" ? std::string("-") : m.verdict_step,
               m.verdict_rms, m.verdict_sigma});
  }
  return t;
}

// Hu 2017 Table 1: simulated and seed (std of DX, px; improvements as fractions).
Table table1_table(const MicrostepResults& r) {
  Table t("table1", {text("row"), text("run"), text("axis"), real("before_sim", "px"), real("before_seed", "px"),
                     real("poly_after_sim", "px"), real("poly_after_seed", "px"), real("poly_improvement_sim", ""),
                     real("poly_improvement_seed", ""), real("sine_after_sim", "px"), real("sine_after_seed", "px"),
                     real("sine_improvement_sim", ""), real("sine_improvement_seed", "")});
  for (const auto& row : table1_rows(r)) {
    auto sd_or = [&](double ReferenceRow::*v) { return row.ref ? row.ref->*v : kNaN; };
    t.add_row({row.label, row.run, ax(row.axis), row.none->metrics.step.std_before, sd_or(&ReferenceRow::before),
               std_after(row.poly), sd_or(&ReferenceRow::poly_after), impr(row.poly),
               sd_or(&ReferenceRow::poly_improvement), std_after(row.sine), sd_or(&ReferenceRow::sine_after),
               impr(row.sine), sd_or(&ReferenceRow::sine_improvement)});
  }
  return t;
}

// The reference runs' formulas applied to the evaluation runs, with the verdicts.
Table transfer_table(const MicrostepResults& r) {
  Table t("transfer", {text("run"), text("description"), text("axis"), text("method"), real("std_dx_before_px", "px"),
                       real("std_dx_after_px", "px"), text("seed_metric"), real("rms_err_before_px", "px"),
                       real("rms_err_after_px", "px"), text("true_error"), real("err_std_before_px", "px"),
                       real("err_std_after_px", "px"), text("periodic_error")});
  for (const auto& m : r.results) {
    const StudyRun* run = r.find(m.run);
    if (run->measured.spec.role != RunRole::Evaluation || m.method == "none") continue;
    const auto& st = m.metrics.step;
    const auto& po = m.metrics.position;
    t.add_row({m.run, describe(r.scenario, *run), ax(m.axis), m.method, st.std_before, st.std_after, m.verdict_step,
               po.rms_before, po.rms_after, m.verdict_rms, m.err_std_before, m.err_std_after, m.verdict_sigma});
  }
  return t;
}

Table findings_table(const MicrostepResults& r) {
  Table t("findings", {text("kind"), text("run"), text("axis"), text("text")});
  for (const auto& f : r.findings) t.add_row({f.kind, f.run, f.axis, f.text});
  return t;
}

// ---- JSON -----------------------------------------------------------------------------

json report_json(const MicrostepResults& r, const analysis::Provenance& prov) {
  json j;
  j["format"] = "starsim.microstep_report";
  j["version"] = 1;
  j["scenario"] = r.scenario.base.file;
  j["convention"] = analysis::kSubpixelConvention;
  j["table1"] = json::array();
  for (const auto& row : table1_rows(r)) {
    json t;
    t["row"] = row.label;
    t["run"] = row.run;
    t["axis"] = ax(row.axis);
    t["simulated"] = {{"before", jnum(row.none->metrics.step.std_before)},
                      {"polynomial_after", jnum(std_after(row.poly))},
                      {"polynomial_improvement", jnum(impr(row.poly))},
                      {"sine_after", jnum(std_after(row.sine))},
                      {"sine_improvement", jnum(impr(row.sine))}};
    if (const ReferenceRow* ref = row.ref; ref)
      t["seed"] = {{"before", jnum(ref->before)},
                   {"polynomial_after", jnum(ref->poly_after)},
                   {"polynomial_improvement", jnum(ref->poly_improvement)},
                   {"sine_after", jnum(ref->sine_after)},
                   {"sine_improvement", jnum(ref->sine_improvement)}};
    j["table1"].push_back(t);
  }
  j["runs"] = json::array();
  for (const auto& run : r.runs) {
    const auto& m = run.measured;
    j["runs"].push_back({{"name", m.spec.name},
                         {"role", m.spec.role == RunRole::Calibration ? "calibration" : "evaluation"},
                         {"source", m.source},
                         {"description", describe(r.scenario, run)},
                         {"positions", m.positions.size()},
                         {"step_x_px", m.step_x_px},
                         {"step_y_px", m.step_y_px},
                         {"saturated_frames", m.saturated_frames}});
  }
  j["results"] = json::array();
  for (const auto& m : r.results) {
    json e = analysis::to_json(m.metrics);
    e["run"] = m.run;
    e["axis"] = ax(m.axis);
    e["method"] = m.method;
    e["domain"] = m.domain;
    e["fitted_on"] = fitted_on(r, m.axis, m.method);
    e["position"]["err_std_before_px"] = jnum(m.err_std_before);
    e["position"]["err_std_after_px"] = jnum(m.err_std_after);
    if (m.method != "none")
      e["verdict"] = {{"std_dx", m.verdict_step}, {"rms_error", m.verdict_rms}, {"sigma_error", m.verdict_sigma}};
    j["results"].push_back(e);
  }
  j["findings"] = json::array();
  for (const auto& f : r.findings)
    j["findings"].push_back({{"kind", f.kind}, {"run", f.run}, {"axis", f.axis}, {"text", f.text}});
  j["models"] = json::object();
  j["notes"] = json::array();
  for (const AxisModels* am : {r.models(Axis::X), r.models(Axis::Y)}) {
    if (!am) continue;
    for (const auto& [name, model] : am->models) j["models"][ax(am->axis)][name] = analysis::to_json(*model, prov);
    for (const auto& n : am->notes) j["notes"].push_back(n);
  }
  return j;
}

// ---- plots ------------------------------------------------------------------------------

std::vector<double> grid(int n) {
  std::vector<double> u(std::size_t(n) + 1);
  for (int i = 0; i <= n; ++i) u[std::size_t(i)] = double(i) / n * (1.0 - 1e-9);
  return u;
}

void write_plots(const MicrostepResults& r, io::OutputDir& out) {
  const CompensationSettings& c = r.scenario.compensation;
  for (const auto& run : r.runs) {
    for (Axis a : {Axis::X, Axis::Y}) {
      const analysis::AxisSeries* s = run.axis(a);
      const AxisModels* am = r.models(a);
      if (!s) continue;
      const std::string base = "plots/" + run.measured.spec.name + "_" + ax(a);
      const std::string U = a == Axis::X ? "UX" : "UY", D = a == Axis::X ? "DX" : "DY";
      const std::vector<double> ux(s->ux.begin(), s->ux.begin() + std::ptrdiff_t(s->steps()));
      // DX against UX with the fitted curves (Hu 2017 Fig. 4, 6).
      PlotSpec p1;
      p1.title = run.measured.spec.name + ": " + D + " vs " + U + " with the reference fits";
      p1.x_label = U + " (sub-pixel coordinate of the step's start)";
      p1.y_label = D + " = dx - mean(dx) (px)";
      p1.x_min = 0.0;
      p1.x_max = 1.0;
      p1.series.push_back({D + " measured (std " + fixed(analysis::sample_std(s->DX), 4) + " px)", ux, s->DX,
                           PlotSeries::Style::Markers, "#1f77b4", {}, {}});
      PlotSpec p2;
      p2.title = run.measured.spec.name + ": residual after compensation, dx_c = P(" + U + ") - " + D;
      p2.x_label = p1.x_label;
      p2.y_label = "dx_c (px)";
      p2.x_min = 0.0;
      p2.x_max = 1.0;
      p2.series.push_back({"no correction (-" + D + ")", ux, {}, PlotSeries::Style::Markers, "#1f77b4", {}, {}});
      for (double v : s->DX) p2.series.back().y.push_back(-v);
      PlotSpec p3;
      p3.title = run.measured.spec.name + ": position error vs " + U;
      p3.x_label = U + " of the measured centroid";
      p3.y_label = "measured - true (px)";
      p3.x_min = 0.0;
      p3.x_max = 1.0;
      p3.series.push_back({"no correction", s->ux, s->error, PlotSeries::Style::Markers, "#1f77b4", {}, {}});
      int k = 0;
      if (am) {
        const auto g = grid(400);
        for (const std::string& method : c.methods) {
          const auto it = am->models.find(method);
          if (it == am->models.end()) continue;
          const auto& model = *it->second;
          const std::string color = kColors[k++ % 7];
          const std::string label = method_label(method, c);
          if (model.domain() == analysis::Domain::Step) {
            PlotSeries curve{label, g, {}, PlotSeries::Style::Line, color, {}, {}};
            for (double u : g) curve.y.push_back(model.evaluate(u));
            p1.series.push_back(curve);
            PlotSeries res{label, ux, {}, PlotSeries::Style::Markers, color, {}, {}};
            for (std::size_t i = 0; i < ux.size(); ++i) res.y.push_back(model.evaluate(ux[i]) - s->DX[i]);
            res.label += " (std " + fixed(analysis::sample_std(res.y), 4) + " px)";
            p2.series.push_back(res);
          } else {
            const std::vector<double> xc = analysis::corrected_positions(model, *s);
            PlotSeries e{label, s->ux, {}, PlotSeries::Style::Markers, color, {}, {}};
            for (std::size_t i = 0; i < xc.size(); ++i) e.y.push_back(xc[i] - s->truth[i]);
            p3.series.push_back(e);
          }
        }
      }
      // DX and UX against the step index: the locked steps, invisible in DX
      // against UX (they pile up on one point), show as runs of equal UX.
      PlotSpec p4;
      p4.title = run.measured.spec.name + ": " + D + " and " + U + " against the step index";
      p4.x_label = "step index i";
      p4.y_label = D + " (px); " + U + " (px, sub-pixel coordinate)";
      std::vector<double> idx, locked_i, locked_u;
      for (std::size_t i = 0; i < s->steps(); ++i) {
        idx.push_back(double(i));
        if (std::abs(s->dx[i]) < 0.2 * std::abs(s->mean_dx)) locked_i.push_back(double(i)), locked_u.push_back(ux[i]);
      }
      p4.series.push_back({U + " of the step's start", idx, ux, PlotSeries::Style::Line, "#7f7f7f", {}, {}});
      p4.series.push_back({"locked steps (" + std::to_string(locked_i.size()) + " of " + std::to_string(s->steps()) +
                               ": |dx| < 20% of the mean step)",
                           locked_i, locked_u, PlotSeries::Style::Markers, "#d62728", {}, {}});
      p4.series.push_back({D + " (std " + fixed(analysis::sample_std(s->DX), 4) + " px)", idx, s->DX,
                           PlotSeries::Style::Line, "#1f77b4", {}, {}});
      const bool table1 = run.measured.spec.name == r.scenario.report.table1_centre ||
                          run.measured.spec.name == r.scenario.report.table1_edge ||
                          run.measured.spec.name == r.scenario.report.table1_diagonal;
      for (const auto& [name, plot] : {std::pair<std::string, const PlotSpec*>{"_dx_vs_ux", &p1}, {"_residuals", &p2},
                                       {"_position_error", &p3}, {"_steps", &p4}}) {
        const std::string svg = render_svg(*plot);
        io::write_text_atomic(out.path(base + name + ".svg"), svg);
        if (table1) io::write_bytes_atomic(out.path(base + name + ".png"), io::svg_to_png(svg));
      }
    }
  }
  // The seed's Figs. 6 and 8 side by side: the 0 deg run and the 8 deg run,
  // before and after the centre's polynomial, against UX, std in the legend.
  const StudyRun* centre = r.find(r.scenario.report.table1_centre);
  const StudyRun* edge = r.find(r.scenario.report.table1_edge);
  const AxisModels* xm = r.models(Axis::X);
  const auto poly = xm ? xm->models.find("polynomial") : decltype(xm->models.find(""))();
  if (centre && edge && centre->x && edge->x && xm && poly != xm->models.end()) {
    PlotSpec p;
    p.title = "Table 1 rows 0 and 8 deg: DX before and dx_c after the centre's polynomial";
    p.x_label = "UX (sub-pixel coordinate of the step's start)";
    p.y_label = "DX before, dx_c = P(UX) - DX after (px)";
    p.x_min = 0.0;
    p.x_max = 1.0;
    p.height_px = 460;
    const char* colours[2][2] = {{"#9ecae1", "#08519c"}, {"#fdae6b", "#a63603"}};
    int k = 0;
    for (const StudyRun* run : {centre, edge}) {
      const analysis::AxisSeries& sx = *run->x;
      const std::vector<double> u(sx.ux.begin(), sx.ux.begin() + std::ptrdiff_t(sx.steps()));
      std::vector<double> after;
      for (std::size_t i = 0; i < u.size(); ++i) after.push_back(poly->second->evaluate(u[i]) - sx.DX[i]);
      const std::string n = run->measured.spec.name;
      p.series.push_back({n + " before (std " + fixed(analysis::sample_std(sx.DX), 4) + " px)", u, sx.DX,
                          PlotSeries::Style::Markers, colours[k][0], {}, {}});
      p.series.push_back({n + " after (std " + fixed(analysis::sample_std(after), 4) + " px)", u, after,
                          PlotSeries::Style::Markers, colours[k][1], {}, {}});
      ++k;
    }
    const std::string svg = render_svg(p);
    io::write_text_atomic(out.path("plots/table1_centre_edge.svg"), svg);
    io::write_bytes_atomic(out.path("plots/table1_centre_edge.png"), io::svg_to_png(svg));
  }
}

}  // namespace


analysis::Provenance model_provenance(const MicrostepScenario& s) {
  analysis::Provenance p;
  p.centroider = analysis::to_json(s.centroid.params);
  p.centroider["threshold_rule"] = s.centroid.threshold == ThresholdRule::Fixed    ? "fixed"
                                   : s.centroid.threshold == ThresholdRule::KSigma ? "k_sigma"
                                                                                    : "none";
  if (s.centroid.threshold == ThresholdRule::KSigma) p.centroider["k_sigma"] = s.centroid.k_sigma;
  p.centroider["roi_half_px"] = s.centroid.roi_half_px;
  p.scenario = {{"file", s.base.file},
                {"reference_x", s.compensation.reference_x},
                {"reference_y", s.compensation.reference_y},
                {"text", s.base.text}};
  return p;
}

std::string microstep_markdown(const MicrostepResults& r) {
  std::ostringstream o;
  markdown_header(o, r);
  markdown_table1(o, r);
  markdown_transfer(o, r);
  markdown_methods(o, r);
  markdown_findings(o, r);
  markdown_notes(o, r);
  return o.str();
}

std::string microstep_summary(const MicrostepResults& r) {
  std::ostringstream o;
  markdown_header(o, r);
  markdown_table1(o, r);
  std::ostringstream f;
  markdown_findings(f, r);
  std::istringstream in(f.str());
  std::string line;
  int kept = 0, total = 0;
  std::ostringstream bullets;
  while (std::getline(in, line))
    if (line.rfind("- ", 0) == 0 && ++total <= 5) bullets << line << "\n", ++kept;
  if (kept) o << "## Key findings\n\n" << bullets.str();
  if (total > kept) o << "- ... " << (total - kept) << " more in report.md\n";
  o << "\nThe full report (transfer of the formulas, both metrics for every run and method, notes) is report.md; "
       "plots in plots/.\n";
  return o.str();
}

std::string write_microstep_report(const MicrostepResults& r, const std::string& out_dir, bool force) {
  io::OutputDir out(out_dir, {force, "microstep"});
  std::string md = write_microstep_files(r, out);
  out.commit();
  return md;
}

std::string write_microstep_files(const MicrostepResults& r, io::OutputDir& out) {
  const std::string md = microstep_markdown(r);
  const analysis::Provenance prov = model_provenance(r.scenario);
  io::write_text_atomic(out.path("report.md"), md);
  io::write_text_atomic(out.path("report.json"), report_json(r, prov).dump(2) + "\n");
  // The result tables, each as CSV and all of them in tables.json (io::Table round trips).
  json tables = json::object();
  for (const Table& t : {table1_table(r), metrics_table(r), transfer_table(r), findings_table(r)}) {
    out.write_table(t.name() + ".csv", t);
    tables[t.name()] = t.to_json();
  }
  tables["positions"] = json::object();
  for (const auto& run : r.runs) {
    const Table t = positions_table(run);
    out.write_table("runs/" + run.measured.spec.name + ".csv", t);
    tables["positions"][run.measured.spec.name] = t.to_json();
  }
  io::write_text_atomic(out.path("tables.json"), tables.dump(1) + "\n");
  io::write_text_atomic(out.path("scenario.toml"), r.scenario.base.text);
  std::map<std::string, analysis::CorrectionSet> sets;
  for (const AxisModels* am : {r.models(Axis::X), r.models(Axis::Y)}) {
    if (!am) continue;
    for (const auto& [name, model] : am->models) {
      io::write_text_atomic(out.path("models/" + ax(am->axis) + "_" + name + ".json"),
                            analysis::to_json(*model, prov).dump(2) + "\n");
      if (model->domain() == analysis::Domain::Position) (am->axis == Axis::X ? sets[name].x : sets[name].y) = model;
    }
  }
  for (const auto& [name, set] : sets)
    io::write_text_atomic(out.path("models/correction_" + name + ".json"), analysis::to_json(set, prov).dump(2) + "\n");
  if (r.scenario.report.plots) write_plots(r, out);
  return md;
}

void check_frames_format(const std::string& v, const std::string& label) {
  io::frame_writer(v, label);
}

std::string run_microstep(const MicrostepScenario& s, const std::string& out_dir, const MicrostepOptions& options) {
  if (!options.frames_format.empty()) check_frames_format(options.frames_format, "frames format");
  // The output folder is locked and checked before the (long) measurement.
  io::OutputDir out(out_dir, {options.force, "microstep"});
  const MicrostepResults r = compute_microstep(s, options.monitor);
  write_microstep_files(r, out);
  if (!options.frames_format.empty())
    for (const auto& run : s.runs)
      if (run.frames_csv.empty()) write_run_frames(s, run, out.path("frames/" + run.name), options.frames_format);
  out.commit();
  options.monitor.note("measured in " + fixed(r.seconds_measure, 2) + " s, fitted and evaluated in " +
                         fixed(r.seconds_fit, 3) + " s");
  return microstep_summary(r);
}

}  // namespace starsim::experiments
