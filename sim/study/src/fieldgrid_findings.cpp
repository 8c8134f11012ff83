// Summaries and findings of the field grid (fieldgrid.h), computed from the cells.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "fieldgrid_detail.h"
#include "starsim/optics/camera.h"

namespace starsim::study::detail {

namespace {

using analysis::Axis;

// +1 helps, -1 hurts, 0 no (significant) change; without replicates the 2% dead band decides.
int effect(const MetricCell& c) {
  if (c.significant == 1) return c.change > 0 ? 1 : -1;
  if (c.significant == 0) return 0;
  const double r = c.after / c.before;
  return r < 0.98 ? 1 : r > 1.02 ? -1 : 0;
}

std::string pct(double f) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(f != 0.0 && std::abs(f) < 0.1 ? 1 : 0) << 100.0 * f << "%";
  return o.str();
}

std::string fx(double v, int d = 4) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(d) << v;
  return o.str();
}

std::string deg(double v) {
  std::ostringstream o;
  o << std::defaultfloat << std::setprecision(4) << v;
  return o.str();
}

}  // namespace

GridMetric headline_metric(const FieldGridScenario& s) {
  return s.grid.metric == "rms" ? GridMetric::Rms : s.grid.metric == "sigma" ? GridMetric::Sigma : GridMetric::StdDx;
}

namespace {

// Per (policy, method, axis) and metric: means before and after, the
// fractions of the cells helped and hurt, the worst cell.
void policy_summaries(FieldGridResults& r) {
  // Cells by (policy, method, axis).
  std::map<std::tuple<std::string, std::string, int>, std::vector<const CellResult*>> by;
  for (const auto& c : r.cells) by[{c.policy, c.method, c.axis == Axis::X ? 0 : 1}].push_back(&c);
  for (const auto& [key, cells] : by) {
    for (GridMetric m : {GridMetric::StdDx, GridMetric::Rms, GridMetric::Sigma}) {
      if (!cells.front()->metric(m)) continue;
      PolicySummary ps;
      ps.policy = std::get<0>(key);
      ps.method = std::get<1>(key);
      ps.axis = std::get<2>(key) == 0 ? Axis::X : Axis::Y;
      ps.metric = m;
      double worst = -1;
      for (const CellResult* c : cells) {
        const MetricCell& mc = *c->metric(m);
        ps.mean_before += mc.before;
        ps.mean_after += mc.after;
        const int e = effect(mc);
        ps.helps += e > 0;
        ps.hurts += e < 0;
        const double ratio = mc.after / mc.before;
        if (ratio > worst) worst = ratio, ps.worst_ix = c->ix, ps.worst_iy = c->iy;
      }
      const double n = double(cells.size());
      ps.mean_before /= n;
      ps.mean_after /= n;
      ps.mean_improvement = 1.0 - ps.mean_after / ps.mean_before;
      ps.helps /= n;
      ps.hurts /= n;
      ps.worst_ratio = worst;
      r.summary.push_back(ps);
    }
  }
  std::stable_sort(r.summary.begin(), r.summary.end(), [](const PolicySummary& a, const PolicySummary& b) {
    return std::tie(a.metric, a.axis) < std::tie(b.metric, b.axis);
  });

}

// The findings of the headline metric: one sentence each, in r.findings.
struct FindingWriter {
  FieldGridResults& r;
  GridMetric M;
  std::string method, label;
  std::ostringstream o;

  const PolicySummary* summary(const std::string& policy, const std::string& m, Axis a) const {
    for (const auto& ps : r.summary)
      if (ps.policy == policy && ps.method == m && ps.axis == a && ps.metric == M) return &ps;
    return nullptr;
  }
  void add(const char* kind, const std::string& axis) {
    r.findings.push_back({kind, axis, o.str()});
    o.str("");
  }
};

// Along one axis: where the centre's formula stops helping, the fractions
// each policy helps and hurts, and each policy's worst cell.
void axis_findings(FindingWriter& w, Axis a) {
  const FieldGridScenario& s = w.r.scenario;
  const GridMetric M = w.M;
  const std::string& method = w.method;
  const std::string& label = w.label;
  FieldGridResults& r = w.r;
  std::ostringstream& o = w.o;
  const std::string an = analysis::axis_name(a);
  // Where the centre's formula stops helping.
  double h_stop = 1e9, h_help = -1, h_hurt = 1e9;
  int helped = 0, hurt = 0, n = 0, stop_ix = 0, stop_iy = 0;
  for (const auto& c : r.cells) {
    if (c.axis != a || c.policy != "centre" || c.method != method) continue;
    const double h = optics::field_height_deg(s.x_deg(c.ix), s.y_deg(c.iy));
    const int e = effect(*c.metric(M));
    ++n;
    if (e > 0) ++helped, h_help = std::max(h_help, h);
    if (e <= 0 && h < h_stop) h_stop = h, stop_ix = c.ix, stop_iy = c.iy;
    if (e < 0) ++hurt, h_hurt = std::min(h_hurt, h);
  }
  o << an << ": the centre's " << method << " formula helps the " << label << " in " << helped << " of " << n
    << " cells (" << pct(double(helped) / n) << ")";
  if (h_stop < 1e9)
    o << "; it stops helping at field height " << deg(h_stop) << " deg (cell (" << deg(s.x_deg(stop_ix)) << ", "
      << deg(s.y_deg(stop_iy)) << ") deg; the farthest cell it still helps is at " << (h_help >= 0 ? deg(h_help) : "-")
      << " deg)";
  else
    o << ", out to the grid's corners";
  if (hurt > 0) o << " and hurts in " << hurt << " cells, the nearest at " << deg(h_hurt) << " deg";
  o << ".";
  w.add("contour", an);
  // Fractions helped / hurt by each policy.
  o << an << ", " << label << " with " << method << ":";
  for (const char* pol : {"centre", "field", "point"})
    if (const PolicySummary* ps = w.summary(pol, method, a))
      o << " " << pol << " helps " << pct(ps->helps) << " and hurts " << pct(ps->hurts) << " of the field (mean "
        << fx(ps->mean_before) << " → " << fx(ps->mean_after) << " px);";
  std::string t = o.str();
  t.back() = '.';
  o.str("");
  o << t;
  w.add("fraction", an);
  for (const char* pol : {"centre", "field", "point"})
    if (const PolicySummary* ps = w.summary(pol, method, a)) {
      const CellResult* c = r.cell(ps->worst_ix, ps->worst_iy, a, pol, method);
      const MetricCell& mc = *c->metric(M);
      o << an << ": the worst cell for " << pol << " " << method << " is (" << deg(s.x_deg(c->ix)) << ", "
        << deg(s.y_deg(c->iy)) << ") deg, " << label << " " << fx(mc.before) << " → " << fx(mc.after) << " px ("
        << (mc.after >= mc.before ? "+" : "") << pct(mc.after / mc.before - 1.0) << ").";
      w.add("worst", an);
    }
}

// The goal figure: the field model against the per-point fit, both axes.
void recovery_finding(FindingWriter& w) {
  const FieldGridScenario& s = w.r.scenario;
  const FieldGridParams& p = s.grid;
  const GridMetric M = w.M;
  const std::string& method = w.method;
  const std::string& label = w.label;
  FieldGridResults& r = w.r;
  std::ostringstream& o = w.o;
  // The goal figure: field model against the per-point fit, both axes.
  // Grid averages (both axes): 1 - mean(after) / mean(before) per policy.
  double before = 0, after_field = 0, after_point = 0;
  int n = 0;
  for (const auto& c : r.cells) {
    if (c.method != method) continue;
    const MetricCell* mc = c.metric(M);
    if (c.policy == "field") after_field += mc->after, before += mc->before, ++n;
    if (c.policy == "point") after_point += mc->after;
  }
  if (n > 0 && method != "fourier2d") {
    r.field_recovery = (before - after_field) / (before - after_point);
    o << "The field-dependent " << method << " model (degree " << p.field_degree << ", fitted on the "
      << p.calibration_nx << " x " << p.calibration_ny << " calibration grid) lowers the " << label
      << " averaged over the " << p.nx << " x " << p.ny << " grid and both axes from " << fx(before / n) << " to "
      << fx(after_field / n) << " px (" << pct(1.0 - after_field / before) << "), the per-point fit to "
      << fx(after_point / n) << " px (" << pct(1.0 - after_point / before) << "): it recovers "
      << pct(r.field_recovery) << " of the per-point improvement (goal: at least 90%, "
      << (r.field_recovery >= 0.9 ? "met" : "not met") << ").";
    w.add("recovery", "-");
  } else {
    r.field_recovery = std::numeric_limits<double>::quiet_NaN();
  }
}

// When the RMS is mostly a constant offset, say so: the pixel-frequency part is sigma.
void offset_findings(FindingWriter& w) {
  const GridMetric M = w.M;
  const std::string& method = w.method;
  FieldGridResults& r = w.r;
  std::ostringstream& o = w.o;
  if (M == GridMetric::Rms)
    for (Axis a : {Axis::X, Axis::Y}) {
      const PolicySummary* rms = w.summary("none", "-", a);
      const PolicySummary* sig = nullptr;
      for (const auto& ps : r.summary)
        if (ps.policy == "none" && ps.axis == a && ps.metric == GridMetric::Sigma) sig = &ps;
      if (!rms || !sig || !(rms->mean_before > 2.0 * sig->mean_before)) continue;
      o << analysis::axis_name(a) << ": the uncorrected RMS error (" << fx(rms->mean_before)
        << " px on average) is mostly a constant offset (its pixel-frequency part, sigma, is " << fx(sig->mean_before)
        << " px), which every position model's constant term removes and a focal-plane calibration would too; "
           "compare the policies on sigma as well (cells.csv, maps/*_sigma_*.fits):";
      for (const char* pol : {"centre", "field", "point"})
        for (const auto& ps : r.summary)
          if (ps.policy == pol && ps.method == method && ps.axis == a && ps.metric == GridMetric::Sigma)
            o << " " << pol << " " << fx(ps.mean_after) << " px, helps " << pct(ps.helps) << ", hurts " << pct(ps.hurts)
              << ";";
      std::string t = o.str();
      t.back() = '.';
      o.str("");
      o << t;
      w.add("offset", analysis::axis_name(a));
    }
}

// The 2-D model against the 1-D one, when both are there.
void two_d_findings(FindingWriter& w) {
  const FieldGridScenario& s = w.r.scenario;
  const GridMetric M = w.M;
  const std::string& method = w.method;
  const std::string& label = w.label;
  std::ostringstream& o = w.o;
  if (method != "fourier2d" && std::find(s.methods.begin(), s.methods.end(), "fourier2d") != s.methods.end() &&
      M != GridMetric::StdDx) {
    for (Axis a : {Axis::X, Axis::Y}) {
      const PolicySummary* f1 = w.summary("field", method, a);
      const PolicySummary* f2 = w.summary("field", "fourier2d", a);
      const PolicySummary* c2 = w.summary("centre", "fourier2d", a);
      if (!f1 || !f2 || !c2) continue;
      o << analysis::axis_name(a) << ": the 2-D (UX, UY) model, field-dependent, leaves a mean " << label << " of "
        << fx(f2->mean_after) << " px (1-D " << method << ": " << fx(f1->mean_after) << " px; the centre's 2-D model: "
        << fx(c2->mean_after) << " px).";
      w.add("two_d", analysis::axis_name(a));
    }
  }
}

}  // namespace

void summarise_fieldgrid(FieldGridResults& r) {
  policy_summaries(r);
  const GridMetric M = headline_metric(r.scenario);
  const std::string mname = metric_name(M);
  FindingWriter w{r, M, r.scenario.grid.method,
                  mname == "rms" ? "RMS position error" : mname == "sigma" ? "position error sigma" : "std(DX)", {}};
  for (Axis a : {Axis::X, Axis::Y}) axis_findings(w, a);
  recovery_finding(w);
  offset_findings(w);
  two_d_findings(w);
}

}  // namespace starsim::study::detail
