// Calibration files (calibrate.h): parsing, validation, the measured curves.
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "calibrate_detail.h"
#include "starsim/analysis/compensation_methods.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_study.h"
#include "starsim/io/table.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"
#include "starsim/study/sweep.h"

namespace starsim::calibrate {

namespace {

using scene::ParamTable;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<std::string> kMetrics{"std_dx", "rms_error", "sigma_error", "s_curve", "locked_fraction",
                                        "scatter", "improvement_pct"};

// The base's numeric value at a plain dotted key (no selectors), if any; a
// key its sensor sets counts (scene/sensor.h).
std::optional<double> base_value(const std::string& text, const std::string& file, const std::string& dir,
                                 const std::string& key) {
  if (key.find('[') != std::string::npos) return std::nullopt;
  const toml::table doc = scene::make_document(text, file, {}, dir).root;
  const toml::node_view<const toml::node> n = doc.at_path(key);
  if (!n || !n.is_number()) return std::nullopt;
  return n.value<double>();
}

Parameter load_parameter(const ParamTable& t, const CalibrationSpec& s) {
  Parameter p;
  p.where = t.where();
  const auto key = t.opt_string("key");
  if (!key || key->empty()) t.fail("key", "every [[calibrate.parameter]] needs the scenario key it fits");
  p.key = *key;
  try {
    scene::parse_override(p.key + "=0");
  } catch (const InputError& e) {
    t.fail("key", "'" + p.key + "' is not a scenario key: " + std::string(e.what()));
  }
  if (p.key == "scene.seed") t.fail("key", "the seeds are common random numbers, not a parameter");
  p.label = t.get_string("label", p.key);
  const auto lo = t.opt_double("min"), hi = t.opt_double("max");
  if (!lo) t.fail("min", "every parameter needs bounds min and max");
  if (!hi) t.fail("max", "every parameter needs bounds min and max");
  if (!(*hi > *lo)) t.fail("max", "must be greater than min (" + scene::message_number(*lo) + ")");
  p.min = *lo;
  p.max = *hi;
  if (const auto st = t.opt_double("start")) {
    if (*st < p.min || *st > p.max) t.fail("start", "must be within [min, max]");
    p.start = *st;
  } else {
    const auto b = base_value(s.base_text, s.base_file, s.base_dir, p.key);
    p.start = b && *b >= p.min && *b <= p.max ? *b : 0.5 * (p.min + p.max);
  }
  if (const auto pr = t.opt_doubles("prior")) {
    if (pr->size() != 2 || !((*pr)[1] > 0)) t.fail("prior", "expected [mean, sigma] with sigma > 0");
    p.prior_mean = (*pr)[0];
    p.prior_sigma = (*pr)[1];
  }
  return p;
}

Target load_target(const ParamTable& t, const std::string& dir) {
  Target g;
  g.where = t.where();
  const auto name = t.opt_string("name");
  if (!name || name->empty()) t.fail("name", "every [[calibrate.target]] needs a name");
  g.name = *name;
  const auto run = t.opt_string("run");
  if (!run || run->empty()) t.fail("run", "name the base scenario's run the target is measured on");
  g.run = *run;
  if (t.has("axis")) g.axis = t.get_choice("axis", "x", {"x", "y"});
  g.weight = t.get_double_in("weight", 1.0, 0.0, 1e6);
  g.curve = t.has("bins") || t.has("frames_csv") || t.get_bool("curve", false);
  if (g.curve) {
    for (const char* k : {"method", "metric", "value", "rel_sigma"})
      if (t.has(k)) t.fail(k, "a curve target compares the uncorrected DX against UX: no " + std::string(k));
    g.bins = int(t.get_int_in("bins", 10, 4, 50));
    if (const auto f = t.opt_string("frames_csv")) {
      if (f->empty()) t.fail("frames_csv", "must name a CSV file");
      std::filesystem::path p(*f);
      if (p.is_relative()) p = std::filesystem::path(dir) / p;
      // Absolute: it reaches the base scenario as an override, which resolves
      // a relative path against the base's folder.
      g.frames_csv = std::filesystem::absolute(p).lexically_normal().string();
      if (!std::filesystem::is_regular_file(g.frames_csv)) t.fail("frames_csv", "no such file: " + g.frames_csv);
    }
    if (t.has("sigma")) g.sigma = t.get_double_in("sigma", 0.0, 1e-9, 10.0, "px");
    return g;
  }
  g.method = t.get_string("method", "none");
  g.metric = t.get_choice("metric", "std_dx", kMetrics);
  if (g.metric == "improvement_pct" && g.method == "none")
    t.fail("metric", "improvement_pct needs a method (the improvement of std(DX) over \"none\")");
  if (g.method != "none" && (g.metric == "locked_fraction" || g.metric == "scatter"))
    t.fail("metric", g.metric + " is a property of the uncorrected run: method \"none\"");
  const auto* method = analysis::find_compensation_method(g.method);
  const bool step_domain = method && method->domain == analysis::CompensationDomain::Step;
  if (step_domain && (g.metric == "rms_error" || g.metric == "sigma_error" || g.metric == "s_curve"))
    t.fail("metric", "'" + g.method + "' corrects steps, not positions: its " + g.metric +
                         " is undefined (use std_dx or improvement_pct)");
  const auto v = t.opt_double("value");
  if (!v) t.fail("value", "every figure target needs its measured value");
  g.value = *v;
  const bool has_s = t.has("sigma"), has_r = t.has("rel_sigma");
  if (has_s == has_r) t.fail(has_s ? "rel_sigma" : "value", "give exactly one of sigma or rel_sigma");
  if (has_s) g.sigma = t.get_double_in("sigma", 0.0, 1e-12, 1e12);
  else g.sigma = t.get_double_in("rel_sigma", 0.0, 1e-6, 10.0) * std::abs(g.value);
  if (!(g.sigma > 0)) t.fail("rel_sigma", "gives sigma 0 for a value of 0: give sigma");
  return g;
}

}  // namespace

namespace detail {

// Mean DX per UX bin of a series' steps (the abscissa is each step's start UX).
void bin_curve(const analysis::AxisSeries& a, int bins, std::vector<double>& mean, std::vector<double>& se,
               std::vector<double>& count) {
  std::vector<double> s(bins, 0.0), s2(bins, 0.0), n(bins, 0.0);
  const auto ux = a.step_ux();
  for (std::size_t i = 0; i < a.DX.size(); ++i) {
    const double u = ux[i] - std::floor(ux[i]);
    const int b = std::min(bins - 1, std::max(0, int(u * bins)));
    s[b] += a.DX[i];
    s2[b] += a.DX[i] * a.DX[i];
    n[b] += 1;
  }
  mean.assign(bins, kNaN);
  se.assign(bins, kNaN);
  count = n;
  for (int b = 0; b < bins; ++b) {
    if (n[b] < 1) continue;
    mean[b] = s[b] / n[b];
    if (n[b] >= 2) {
      const double var = std::max(0.0, (s2[b] - n[b] * mean[b] * mean[b]) / (n[b] - 1));
      se[b] = std::sqrt(var / n[b]);
    }
  }
}

analysis::Axis axis_of(const std::string& a) { return a == "y" ? analysis::Axis::Y : analysis::Axis::X; }

}  // namespace detail

namespace {

// [calibrate.optimizer]
OptimizerSettings load_optimizer(const ParamTable& o) {
  OptimizerSettings op;
  op.global = o.get_choice("global", "direct_l", {"direct_l", "crs2", "isres", "none"});
  op.local = o.get_choice("local", "bobyqa", {"bobyqa", "neldermead", "sbplx", "cobyla", "none"});
  if (op.global == "none" && op.local == "none") o.fail("local", "global and local cannot both be \"none\"");
  op.global_evaluations = int(o.get_int_in("global_evaluations", 60, 1, 100000));
  op.local_evaluations = int(o.get_int_in("local_evaluations", 60, 1, 100000));
  op.xtol_rel = o.get_double_in("xtol_rel", 1e-4, 1e-12, 0.5);
  op.curvature_step = o.get_double_in("curvature_step", 0.02, 1e-6, 0.25);
  op.profile_points = int(o.get_int_in("profile_points", 9, 0, 101));
  if (op.profile_points == 1) o.fail("profile_points", "a slice needs 0 (none) or at least 2 points");
  op.seed = std::uint64_t(o.get_int_in("seed", 1, 0, std::numeric_limits<long long>::max()));
  return op;
}

}  // namespace

CalibrationSpec parse_calibration(const std::string& text, const std::string& file, const std::string& dir,
                                  const std::vector<scene::Override>& overrides) {
  CalibrationSpec s;
  s.file = file;
  s.text = text;
  s.dir = dir;
  const toml::table doc = scene::parse_toml(text, file);
  const ParamTable root(doc, file);
  root.set_driver("starsim calibrate", scene::all_sections());
  if (!root.has_table("calibrate")) root.fail("calibrate", "a calibration file needs a [calibrate] section");
  const ParamTable t = root.sub("calibrate");
  s.title = t.get_string("title", std::filesystem::path(file).stem().string());
  const study::BaseScenario b = study::load_base_scenario(t, dir);
  s.base = b.base;
  s.base_file = b.file;
  s.base_text = b.text;
  s.base_dir = b.dir;
  s.overrides = study::read_override_lists(t);
  s.overrides.insert(s.overrides.end(), overrides.begin(), overrides.end());
  s.replicates = int(t.get_int_in("replicates", 4, 1, 100));

  s.optimizer = load_optimizer(t.sub("optimizer"));

  const auto params = t.tables("parameter");
  if (params.empty()) t.fail("parameter", "give at least one [[calibrate.parameter]]");
  if (params.size() > 20) t.fail("parameter", "at most 20 parameters");
  std::set<std::string> keys;
  for (const auto& p : params) {
    s.parameters.push_back(load_parameter(p, s));
    if (!keys.insert(s.parameters.back().key).second) p.fail("key", "the key '" + s.parameters.back().key + "' is fitted twice");
  }
  const auto targets = t.tables("target");
  if (targets.empty()) t.fail("target", "give at least one [[calibrate.target]]");
  if (targets.size() > 200) t.fail("target", "at most 200 targets");
  std::set<std::string> names;
  for (const auto& g : targets) {
    s.targets.push_back(load_target(g, dir));
    if (!names.insert(s.targets.back().name).second) g.fail("name", "two targets are named '" + s.targets.back().name + "'");
  }
  root.check_unused();

  // The base at the start: the runs the targets name, their axes; the runs a
  // curve target measures are simulated by the model (their frames_csv removed).
  experiments::MicrostepScenario start;
  try {
    start = experiments::parse_microstep_scenario(s.base_text, s.base_file, s.base_dir, s.overrides);
  } catch (const InputError& e) {
    t.fail("base", e.what());
  }
  for (std::size_t i = 0; i < s.targets.size(); ++i) {
    Target& g = s.targets[i];
    const ParamTable& gt = targets[i];
    const experiments::RunSpec* r = start.find_run(g.run);
    if (!r) gt.fail("run", "the base scenario has no run named '" + g.run + "'");
    const auto ax = experiments::run_axes(*r);
    if (!gt.has("axis")) {
      if (ax.x && ax.y) gt.fail("run", "run '" + g.run + "' moves along x and y: give axis");
      g.axis = ax.x ? "x" : "y";
    } else if (g.axis == "x" ? !ax.x : !ax.y) {
      gt.fail("axis", "run '" + g.run + "' does not move along " + g.axis);
    }
    if (g.curve) {
      if (g.frames_csv.empty() && !r->frames_csv.empty())
        g.frames_csv = std::filesystem::absolute(r->frames_csv).lexically_normal().string();
      if (g.frames_csv.empty())
        gt.fail("frames_csv", "the measured frames of the curve: give frames_csv (run '" + g.run + "' has none)");
    } else if (g.method != "none" && !start.compensation.wants(g.method)) {
      gt.fail("method", "'" + g.method + "' is not among the base's compensation.methods");
    }
  }
  std::set<std::string> unset_done;
  for (const auto& r : start.runs)
    if (!r.frames_csv.empty() && unset_done.insert(r.name).second)
      s.overrides.push_back(scene::parse_unset("microstep.run[name=" + r.name + "].frames_csv"));

  // The measured curves: each run's frames analysed with the base's centroider.
  for (std::size_t i = 0; i < s.targets.size(); ++i) {
    Target& g = s.targets[i];
    if (!g.curve) continue;
    std::vector<scene::Override> ov = s.overrides;
    ov.push_back({"microstep.run[name=" + g.run + "].frames_csv", detail::quoted(g.frames_csv)});
    try {
      experiments::MicrostepScenario m =
          experiments::parse_microstep_scenario(s.base_text, s.base_file, s.base_dir, ov);
      std::vector<experiments::RunSpec> kept{m.run(g.run)};
      m.runs = kept;
      m.compensation.reference_x.clear();
      m.compensation.reference_y.clear();
      m.compensation.methods.clear();
      m.compensation.model_file.clear();
      m.compensation.model_x = m.compensation.model_y = nullptr;
      const auto res = experiments::compute_microstep(m);
      const analysis::AxisSeries* a = res.find(g.run)->axis(detail::axis_of(g.axis));
      if (!a) targets[i].fail("axis", "the measured run has no " + g.axis + " series");
      detail::bin_curve(*a, g.bins, g.curve_value, g.curve_sigma, g.curve_count);
      int used = 0;
      for (int b = 0; b < g.bins; ++b) {
        if (g.sigma > 0 && std::isfinite(g.curve_value[b])) g.curve_sigma[b] = g.sigma;
        // A bin of fewer than 3 steps or without a spread is left out: its
        // mean depends on which UX the few steps hit, not only on the curve.
        if (!(g.curve_sigma[b] > 0) || g.curve_count[b] < 3) g.curve_sigma[b] = kNaN;
        used += std::isfinite(g.curve_sigma[b]);
      }
      if (used < 3) targets[i].fail("bins", "fewer than 3 bins of the measured curve hold 3 steps or more: fewer bins");
    } catch (const InputError& e) {
      targets[i].fail("frames_csv", e.what());
    }
  }

  // Every bound must be a scenario the loader accepts.
  for (std::size_t i = 0; i < s.parameters.size(); ++i) {
    const Parameter& p = s.parameters[i];
    for (const double v : {p.min, p.max, p.start}) {
      std::vector<scene::Override> ov = s.overrides;
      ov.push_back({p.key, detail::literal(v)});
      try {
        experiments::parse_microstep_scenario(s.base_text, s.base_file, s.base_dir, ov);
      } catch (const InputError& e) {
        params[i].fail(v == p.min ? "min" : v == p.max ? "max" : "start",
                       "the base scenario refuses " + p.key + " = " + scene::message_number(v) + ": " + e.what());
      }
    }
  }
  // The runs the model simulates: the targets' runs, the references of the
  // axes a compensated target needs, and the calibration runs of fourier2d.
  std::set<std::string> runs;
  for (const auto& g : s.targets) {
    runs.insert(g.run);
    if (g.curve || g.method == "none") continue;
    const std::string& ref = g.axis == "x" ? start.compensation.reference_x : start.compensation.reference_y;
    if (!ref.empty()) runs.insert(ref);
    if (g.method == "fourier2d")
      for (const auto& r : start.runs)
        if (r.role == experiments::RunRole::Calibration && (g.axis == "x" ? experiments::run_axes(r).x : experiments::run_axes(r).y))
          runs.insert(r.name);
  }
  for (const auto& r : start.runs)
    if (runs.count(r.name)) s.runs.push_back(r.name);
  return s;
}

CalibrationSpec load_calibration(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_calibration(scene::read_scenario_text(path), path, p.has_parent_path() ? p.parent_path().string() : ".",
                           overrides);
}

}  // namespace starsim::calibrate
