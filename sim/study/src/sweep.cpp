// Sweep files and plans (sweep.h).
#include "starsim/core/parallel.h"
#include "starsim/study/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/rng.h"
#include "starsim/scene/param_table.h"
#include "starsim/io/table.h"

namespace starsim::study {

namespace {

// The sensor a value of an axis over `sensor` names: a relative path is the
// sweep file's (resolved against `dir`), not the base scenario's.
std::string sensor_axis_path(const SweepAxis& a, const std::string& v, const std::string& dir) {
  std::string path = scene::sensor_named_by(v, a.where + ": axis 'sensor' value " + v);
  if (path.rfind("builtin:", 0) != 0 && std::filesystem::path(path).is_relative())
    path = (std::filesystem::path(dir) / path).lexically_normal().string();
  return path;
}

// `s` as a TOML string value (an override's value text).
std::string toml_string(const std::string& s) {
  std::ostringstream os;
  os << toml::value<std::string>(s);
  return os.str();
}

using scene::ParamTable;
using io::round_trip;

constexpr std::size_t kMaxPoints = 100000, kMaxTasks = 1000000;
const std::vector<std::string> kMetricNames{"std_dx", "rms_error", "sigma_error", "s_curve", "locked_fraction",
                                            "scatter_over_crb"};

// A number as an override value: integers stay integers, reals keep a '.' or
// an exponent so that TOML reads them back as the same double.
std::string number_literal(double v, bool integer) {
  if (integer) return std::to_string(static_cast<long long>(v));
  std::string s = round_trip(v);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

std::string toml_literal(const toml::node& n) {
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) return number_literal(f->get(), false);
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* s = n.as_string()) {
    std::string o = "\"";
    for (char c : s->get()) {
      if (c == '"' || c == '\\') o += '\\';
      o += c;
    }
    return o + "\"";
  }
  return "";
}

// The value as shown in labels: strings without quotes.
std::string shown(const std::string& literal) {
  if (literal.size() >= 2 && literal.front() == '"') {
    std::string o;
    for (std::size_t i = 1; i + 1 < literal.size(); ++i) {
      if (literal[i] == '\\' && i + 2 < literal.size()) ++i;
      o += literal[i];
    }
    return o;
  }
  return literal;
}

SweepAxis load_axis(const ParamTable& t) {
  SweepAxis a;
  a.where = t.where();
  const auto key = t.opt_string("key");
  if (!key || key->empty()) t.fail("key", "every [[sweep.axis]] needs the scenario key it sweeps");
  a.key = *key;
  try {
    scene::parse_override(a.key + "=0");
  } catch (const InputError& e) {
    t.fail("key", "'" + a.key + "' is not a scenario key: " + std::string(e.what()));
  }
  if (a.key == "scene.seed") t.fail("key", "seeds are set by sweep.replicates and sweep.seeds, not by an axis");
  a.label = t.get_string("label", a.key);
  const bool integer = t.get_bool("integer", false);
  const int given = int(t.has("values")) + int(t.has("linspace")) + int(t.has("logspace"));
  if (given != 1) t.fail(given ? "values" : "key", "give exactly one of values, linspace or logspace");
  if (t.has("values")) {
    if (t.has("integer")) t.fail("integer", "applies to linspace and logspace, not to a list of values");
    const auto* arr = t.opt_array("values");
    if (!arr) t.fail("values", "expected an array of values");
    if (arr->empty()) t.fail("values", "the axis is empty: give at least one value");
    for (const auto& n : *arr) {
      const std::string lit = toml_literal(n);
      if (lit.empty()) t.fail("values", std::string("values must be numbers, strings or booleans, got ") +
                                            scene::toml_type_name(n));
      a.values.push_back(lit);
      a.numeric.push_back(n.is_number() ? n.value<double>().value_or(std::nan("")) : std::nan(""));
    }
  } else {
    const std::string k = t.has("linspace") ? "linspace" : "logspace";
    a.log = k == "logspace";
    const auto v = t.opt_doubles(k);
    if (!v || v->size() != 3) t.fail(k, "expected [start, stop, n]");
    const double lo = (*v)[0], hi = (*v)[1], nn = (*v)[2];
    if (!(nn >= 1 && nn <= double(kMaxPoints) && nn == std::floor(nn)))
      t.fail(k, "n (the third entry) must be an integer in 1..100000");
    if (a.log && !(lo > 0 && hi > 0)) t.fail(k, "logspace needs start > 0 and stop > 0");
    const int n = int(nn);
    for (int i = 0; i < n; ++i) {
      const double f = n == 1 ? 0.0 : double(i) / double(n - 1);
      double x = a.log ? std::exp(std::log(lo) + f * (std::log(hi) - std::log(lo))) : lo + f * (hi - lo);
      if (i == n - 1 && n > 1) x = hi;  // the stop exactly
      // 12 significant digits: 0.3, not 0.30000000000000004 (the value the
      // points show and the scenario receives).
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.12g", x);
      x = std::strtod(buf, nullptr);
      if (integer) x = std::round(x);
      a.numeric.push_back(x);
      a.values.push_back(number_literal(x, integer));
    }
  }
  std::set<std::string> seen;
  for (const auto& v : a.values)
    if (!seen.insert(v).second)
      t.fail(t.has("values") ? "values" : t.has("linspace") ? "linspace" : "logspace",
             "the value " + v + " appears twice on the axis (after rounding)");
  return a;
}

}  // namespace

std::string SweepAxis::display(std::size_t i) const {
  if (std::isfinite(numeric[i]) && values[i].find_first_not_of("0123456789+-.eE") == std::string::npos) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", numeric[i]);
    return b;
  }
  return shown(values[i]);
}

std::string SweepAxis::name() const {
  const std::size_t dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

bool SweepAxis::is_numeric() const {
  for (double v : numeric)
    if (!std::isfinite(v)) return false;
  return true;
}

std::vector<scene::Override> read_override_lists(const ParamTable& t) {
  std::vector<scene::Override> out;
  auto take = [&](const char* key, scene::Override (*parse)(const std::string&)) {
    if (const auto list = t.opt_strings(key))
      for (const auto& item : *list) {
        try {
          out.push_back(parse(item));
        } catch (const InputError& e) {
          t.fail(key, e.what());
        }
      }
  };
  take("unset", &scene::parse_unset);
  take("set", &scene::parse_override);
  return out;
}

SweepSpec parse_sweep(const std::string& text, const std::string& file, const std::string& dir,
                      const std::vector<scene::Override>& overrides) {
  const toml::table doc = scene::parse_toml(text, file);
  const ParamTable root(doc, file);
  root.set_driver("starsim sweep", scene::all_sections());
  root.skip("regress");  // a regression study is a sweep too (regress.h)
  SweepSpec s = parse_sweep_section(root, text, file, dir, overrides);
  root.check_unused();
  return s;
}

BaseScenario load_base_scenario(const ParamTable& t, const std::string& dir) {
  BaseScenario b;
  const auto base = t.opt_string("base");
  if (!base || base->empty()) t.fail("base", "name the base scenario: a path relative to this file, or \"builtin:hu2017\"");
  b.base = *base;
  if (b.base == "builtin:hu2017") {
    b.file = "<builtin:hu2017>";
    b.text = experiments::default_microstep_scenario_text();
    b.dir = ".";
  } else if (b.base.rfind("builtin:", 0) == 0) {
    t.fail("base", "'" + b.base + "' is not a built-in scenario (there is \"builtin:hu2017\")");
  } else {
    std::filesystem::path p(b.base);
    if (p.is_relative()) p = std::filesystem::path(dir) / p;
    b.file = p.lexically_normal().string();
    try {
      b.text = scene::read_scenario_text(b.file);
    } catch (const InputError& e) {
      t.fail("base", e.what());
    }
    b.dir = p.has_parent_path() ? p.parent_path().string() : ".";
  }
  b.sensor_text = scene::named_sensor_text(b.text, b.file, b.dir);
  return b;
}

SweepSpec parse_sweep_section(const ParamTable& root, const std::string& text, const std::string& file,
                              const std::string& dir, const std::vector<scene::Override>& overrides) {
  SweepSpec s;
  s.file = file;
  s.dir = dir;
  s.text = text;
  s.overrides = overrides;
  if (!root.has_table("sweep")) root.fail("sweep", "a sweep file needs a [sweep] section");
  const ParamTable t = root.sub("sweep");
  s.title = t.get_string("title", std::filesystem::path(file).stem().string());
  const BaseScenario b = load_base_scenario(t, dir);
  s.base = b.base;
  s.base_file = b.file;
  s.base_text = b.text;
  s.base_sensor_text = b.sensor_text;
  s.base_dir = b.dir;
  // sweep.unset (keys of the base removed, e.g. microstep.electrons when an
  // axis sweeps microstep.peak_full_scale), then sweep.set (fixed overrides
  // "KEY=VALUE" as --set takes them), then the command line's, then the axes.
  const std::vector<scene::Override> fixed = read_override_lists(t);
  s.overrides.insert(s.overrides.begin(), fixed.begin(), fixed.end());
  const std::string mode = t.get_choice("mode", "grid", {"grid", "zip"});
  s.mode = mode == "zip" ? SweepMode::Zip : SweepMode::Grid;
  s.replicates = int(t.get_int_in("replicates", 1, 1, 1000));
  s.seeds = t.get_choice("seeds", "common", {"common", "independent"}) == "independent" ? SeedPolicy::Independent
                                                                                        : SeedPolicy::Common;
  if (const auto r = t.opt_strings("runs")) {
    if (r->empty()) t.fail("runs", "list at least one run (or leave the key out for all runs)");
    std::set<std::string> seen;
    for (const auto& x : *r)
      if (!seen.insert(x).second) t.fail("runs", "run '" + x + "' is listed twice");
    s.runs = *r;
  }
  if (const auto r = t.opt_strings("plot_runs")) s.plot_runs = *r;
  if (const auto m = t.opt_strings("metrics")) {
    for (const auto& x : *m) {
      bool ok = false;
      for (const auto& k : kMetricNames) ok = ok || k == x;
      if (!ok) t.fail("metrics", "'" + x + "' is not one of std_dx, rms_error, sigma_error, s_curve, locked_fraction, scatter_over_crb");
    }
    if (m->empty()) t.fail("metrics", "list at least one metric");
    s.metrics = *m;
  }
  const auto axes = t.tables("axis");
  if (axes.size() > 8) t.fail("axis", "at most 8 axes");
  std::set<std::string> keys;
  for (const auto& a : axes) {
    s.axes.push_back(load_axis(a));
    if (!keys.insert(s.axes.back().key).second) a.fail("key", "the key '" + s.axes.back().key + "' is swept twice");
  }
  // An axis over sensors: their texts are part of what the points depend on.
  for (const auto& a : s.axes) {
    if (a.key != "sensor") continue;
    for (const auto& v : a.values) {
      std::string file;
      s.base_sensor_text += '\x1e' + scene::read_sensor_text(sensor_axis_path(a, v, dir), a.where, dir, file);
    }
  }
  if (s.mode == SweepMode::Zip)
    for (std::size_t i = 1; i < axes.size(); ++i)
      if (s.axes[i].values.size() != s.axes[0].values.size())
        axes[i].fail("key", "zip axes must have equal lengths: '" + s.axes[i].key + "' has " +
                                std::to_string(s.axes[i].values.size()) + " values, '" + s.axes[0].key + "' has " +
                                std::to_string(s.axes[0].values.size()));
  std::size_t n = s.mode == SweepMode::Zip && !s.axes.empty() ? s.axes[0].values.size() : 1;
  if (s.mode == SweepMode::Grid)
    for (const auto& a : s.axes) {
      n *= a.values.size();
      if (n > kMaxPoints) t.fail("axis", "the grid has more than 100000 points");
    }
  if (n * std::size_t(s.replicates) > kMaxTasks) t.fail("replicates", "points x replicates must be at most 1000000");
  return s;
}

SweepSpec load_sweep(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_sweep(scene::read_scenario_text(path), path, p.has_parent_path() ? p.parent_path().string() : ".",
                     overrides);
}

SweepPlan plan_sweep(const SweepSpec& spec, const std::function<bool(std::size_t)>& load) {
  SweepPlan plan;
  plan.spec = spec;
  // Value indices of every point.
  std::vector<std::vector<std::size_t>> combos;
  if (spec.mode == SweepMode::Zip && !spec.axes.empty()) {
    for (std::size_t i = 0; i < spec.axes[0].values.size(); ++i) combos.push_back(std::vector<std::size_t>(spec.axes.size(), i));
  } else {
    combos.push_back({});
    for (const auto& a : spec.axes) {
      std::vector<std::vector<std::size_t>> next;
      for (const auto& c : combos)
        for (std::size_t v = 0; v < a.values.size(); ++v) {
          auto d = c;
          d.push_back(v);
          next.push_back(std::move(d));
        }
      combos = std::move(next);
    }
  }
  const std::string where = spec.file;
  // Points are loaded in parallel (each one the whole scenario loader); the
  // error reported is that of the first bad point in plan order.
  auto make_point = [&](std::size_t p) {
    SweepPoint pt;
    pt.index = p;
    pt.value = combos[p];
    std::vector<scene::Override> ov = spec.overrides;
    for (std::size_t a = 0; a < spec.axes.size(); ++a) {
      const SweepAxis& ax = spec.axes[a];
      const std::string& v = ax.values[combos[p][a]];
      ov.push_back({ax.key, ax.key == "sensor" ? toml_string(sensor_axis_path(ax, v, spec.dir)) : v});
      pt.key += (a ? ";" : "") + ax.key + "=" + v;
      pt.label += (a ? ", " : "") + ax.name() + "=" + ax.display(combos[p][a]);
    }
    if (spec.axes.empty()) pt.label = "base";
    if (p > 0 && load && !load(p)) {
      pt.loaded = false;
      return pt;
    }
    try {
      pt.scenario = experiments::parse_microstep_scenario(spec.base_text, spec.base_file, spec.base_dir, ov);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      for (std::size_t a = 0; a < spec.axes.size(); ++a) {
        const scene::Override o{spec.axes[a].key, spec.axes[a].values[combos[p][a]]};
        if (msg.find(o.origin()) != std::string::npos)
          throw InputError(spec.axes[a].where + ": axis '" + o.key + "' value " + o.value + ": " + msg);
      }
      throw InputError(where + ": point " + pt.label + ": " + msg);
    }
    auto& s = pt.scenario;
    if (!spec.runs.empty()) {
      std::vector<experiments::RunSpec> kept;
      for (const auto& name : spec.runs) {
        const experiments::RunSpec* r = s.find_run(name);
        if (!r) throw InputError(where + ": key 'sweep.runs': the base scenario has no run named '" + name + "'");
        kept.push_back(*r);
      }
      std::sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
      // A reference left out is fine when no kept run moves along its axis.
      for (std::string* ref : {&s.compensation.reference_x, &s.compensation.reference_y}) {
        if (ref->empty() || std::find(spec.runs.begin(), spec.runs.end(), *ref) != spec.runs.end()) continue;
        const bool x = ref == &s.compensation.reference_x;
        bool needed = false;
        for (const auto& r : kept) needed = needed || (x ? experiments::run_axes(r).x : experiments::run_axes(r).y);
        if (needed)
          throw InputError(where + ": key 'sweep.runs': leaves out run '" + *ref + "', the reference of the " +
                           (x ? "x" : "y") + " compensation fits (compensation.reference_" + (x ? "x" : "y") +
                           "), which kept runs along " + (x ? "x" : "y") + " need");
        ref->clear();
      }
      s.runs = std::move(kept);
    }
    return pt;
  };
  std::vector<SweepPoint> points(combos.size());
  std::vector<std::string> errors(combos.size());
  starsim::parallel_for(std::size_t(0), combos.size(), [&](std::size_t p) {
    try {
      points[p] = make_point(p);
    } catch (const InputError& e) {
      errors[p] = e.what();
    }
  });
  for (const auto& e : errors)
    if (!e.empty()) throw InputError(e);
  plan.points = std::move(points);
  // Runs plotted.
  const auto& s0 = plan.points.front().scenario;
  if (plan.spec.plot_runs.empty()) {
    plan.spec.plot_runs.push_back(!s0.compensation.reference_x.empty() ? s0.compensation.reference_x
                                                                       : s0.runs.front().name);
  }
  for (const auto& r : plan.spec.plot_runs)
    if (!s0.find_run(r))
      throw InputError(where + ": key 'sweep.plot_runs': '" + r + "' is not a simulated run" +
                       (spec.runs.empty() ? std::string() : std::string(" (see sweep.runs)")));
  // Tasks and seeds.
  for (const auto& pt : plan.points)
    for (int r = 0; r < spec.replicates; ++r) {
      SweepTask t;
      t.point = pt.index;
      t.replicate = r;
      const std::uint64_t base = pt.scenario.base.seed;
      const std::string rep = "replicate=" + std::to_string(r);
      t.seed = spec.seeds == SeedPolicy::Common ? (r == 0 ? base : derive_seed(base, rep))
                                                : derive_seed(base, pt.key + ";" + rep);
      char id[40];
      std::snprintf(id, sizeof id, "%016llx-r%d", (unsigned long long)derive_seed(0, pt.key), r);
      t.id = id;
      plan.tasks.push_back(t);
    }
  return plan;
}

}  // namespace starsim::study
