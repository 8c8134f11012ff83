// Regression baselines: loading a study, running it, the baseline file, the
// comparison and its reporters (regress.h).
#include "starsim/study/regress.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/core/rng.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"
#include "starsim/study/sweep_run.h"

namespace starsim::study {

namespace fs = std::filesystem;
using scene::ParamTable;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
bool is_metric(const std::string& m) {
  const auto& all = task_metric_names();
  return std::find(all.begin(), all.end(), m) != all.end();
}

std::string metric_list() {
  std::string s;
  for (const auto& m : task_metric_names()) s += (s.empty() ? "" : ", ") + m;
  return s;
}

// Shortest decimal that reads back to the same double (TOML nan / inf).
std::string exact(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[40];
  const auto r = std::to_chars(b, b + sizeof b, v);
  std::string s(b, r.ptr);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // a TOML float, not an integer
  return s;
}

std::string g(double v, int digits = 4) {
  if (std::isnan(v)) return "nan";
  char b[32];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

std::string quoted(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", unsigned(c));
      o += b;
      continue;
    }
    o += c;
  }
  return o + "\"";
}

std::string hash_of(const SweepSpec& s, std::size_t file_overrides) {
  constexpr char sep = '\x1f';  // cannot occur in TOML text
  std::string all = s.base_text;
  if (!s.base_sensor_text.empty()) all += sep + std::string("sensor=") + s.base_sensor_text;
  all += sep + std::string("mode=") + std::to_string(int(s.mode)) + ";replicates=" + std::to_string(s.replicates) +
         ";seeds=" + std::to_string(int(s.seeds));
  for (const auto& a : s.axes) {
    all += sep + a.key;
    for (const auto& v : a.values) all += '=' + v + sep;
  }
  for (const auto& r : s.runs) all += sep + std::string("run=") + r;
  for (std::size_t i = 0; i < file_overrides && i < s.overrides.size(); ++i) all += sep + s.overrides[i].origin();
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", (unsigned long long)derive_seed(0xba5e11e5ULL, all));
  return b;
}

// A point as baselines and requirements name it: its key, "base" without axes.
std::string point_name(const SweepPoint& pt) { return pt.key.empty() ? "base" : pt.key; }

Requirement load_requirement(const ParamTable& t) {
  Requirement r;
  r.where = t.where();
  const auto metric = t.opt_string("metric");
  if (!metric) t.fail("metric", "name the metric the requirement limits (" + metric_list() + ")");
  if (!is_metric(*metric)) t.fail("metric", "'" + *metric + "' is not one of " + metric_list());
  r.metric = *metric;
  r.method = t.get_string("method", "*");
  r.run = t.get_string("run", "*");
  r.axis = t.get_choice("axis", "*", {"*", "x", "y"});
  r.point = t.get_string("point", "*");
  for (const char* k : {"run", "method", "point"}) r.at[k] = t.where(k) + ": key '" + t.qualified(k) + "'";
  const auto mn = t.opt_double("min"), mx = t.opt_double("max"), im = t.opt_double("improvement_min_pct");
  if (int(bool(mn)) + int(bool(mx)) + int(bool(im)) != 1)
    t.fail("min", "give exactly one of min, max, improvement_min_pct");
  if (im && r.method == "none") t.fail("method", "an improvement is of a method over \"none\": name a method or \"*\"");
  r.kind = mn ? Requirement::Kind::Min : mx ? Requirement::Kind::Max : Requirement::Kind::ImprovementMin;
  r.limit = mn ? *mn : mx ? *mx : *im;
  const std::string what = (r.method == "*" ? std::string("every method") : r.method) +
                           (r.run == "*" ? "" : " on " + r.run) + (r.axis == "*" ? "" : " (" + r.axis + ")") +
                           (r.point == "*" ? "" : " at " + r.point);
  std::string gen = r.kind == Requirement::Kind::ImprovementMin
                        ? "improvement of " + r.metric + " by " + what + " >= " + g(r.limit) + "%"
                        : r.metric + " of " + what + (r.kind == Requirement::Kind::Min ? " >= " : " <= ") + g(r.limit);
  r.text = t.get_string("text", gen);
  return r;
}

}  // namespace

// ---------------------------------------------------------------- loading

RegressSpec load_regress(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::string text = scene::read_scenario_text(path);
  const toml::table doc = scene::parse_toml(text, path);
  const ParamTable root(doc, path);
  root.set_driver("starsim regress", scene::all_sections());
  const fs::path p(path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : ".";
  RegressSpec s;
  s.file = path;
  s.text = text;
  s.name = p.stem().string();
  if (!root.has_table("regress") && !root.has_table("sweep"))
    root.fail("regress", "a regression study needs a [regress] section (and a [sweep], or regress.study naming one)");
  // [regress] is read first: its overrides go after the sweep's own.
  std::optional<ParamTable> rt;
  if (root.has_table("regress")) rt = root.sub("regress");
  std::vector<scene::Override> file_ov;
  std::optional<int> replicates;
  std::optional<std::string> study;
  if (rt) {
    file_ov = read_override_lists(*rt);
    if (rt->has("replicates")) replicates = int(rt->get_int_in("replicates", 2, 1, 1000));
    study = rt->opt_string("study");
    if (const auto c = rt->opt_strings("compare")) {
      if (c->empty()) rt->fail("compare", "list at least one metric");
      for (const auto& m : *c)
        if (!is_metric(m)) rt->fail("compare", "'" + m + "' is not one of " + metric_list());
      s.compare = *c;
    }
    s.alpha = rt->get_double("alpha", 0.01);
    if (!(s.alpha > 0 && s.alpha < 0.5)) rt->fail("alpha", "must be in (0, 0.5)");
    s.sides = rt->get_choice("sides", "two", {"two", "worse"}) == "worse" ? Sides::Worse : Sides::Two;
    s.tolerance_abs = rt->get_double_in("tolerance_abs", 1e-9, 0, 1e6);
    s.tolerance_rel = rt->get_double_in("tolerance_rel", 1e-6, 0, 10);
    for (const auto& req : rt->tables("require")) s.requirements.push_back(load_requirement(req));
    const std::string b = rt->get_string("baseline", s.name + ".baseline.toml");
    if (b.empty()) rt->fail("baseline", "must name a file");
    fs::path bp(b);
    if (bp.is_relative()) bp = fs::path(dir) / bp;
    s.baseline_file = bp.lexically_normal().string();
  } else {
    s.baseline_file = (fs::path(dir) / (s.name + ".baseline.toml")).lexically_normal().string();
  }
  std::vector<scene::Override> all = file_ov;
  all.insert(all.end(), overrides.begin(), overrides.end());
  // A field-grid study: regress.study names a scenario with [fieldgrid].
  if (study) {
    fs::path sp(*study);
    if (sp.is_relative()) sp = fs::path(dir) / sp;
    const std::string sf = sp.lexically_normal().string();
    bool grid = false;
    try {
      grid = scene::parse_toml(scene::read_scenario_text(sf), sf).contains("fieldgrid");
    } catch (const InputError& e) {
      rt->fail("study", e.what());
    }
    if (grid) {
      if (root.has_table("sweep")) rt->fail("study", "this file has its own [sweep]: remove one of the two");
      try {
        auto g = std::make_shared<FieldGridScenario>(load_fieldgrid_scenario(sf, all));
        if (replicates) g->grid.replicates = *replicates;
        s.fieldgrid = g;
      } catch (const InputError& e) {
        rt->fail("study", e.what());
      }
      root.check_unused();
      s.command_line_overrides = overrides.size();
      s.sweep.overrides = all;  // as for a sweep: the file's, then the command line's
      // The hash: the grid scenario file's text, replicates and the study file's overrides (not the command line's).
      std::string h = scene::read_scenario_text(sf) + "\x1freplicates=" + std::to_string(s.fieldgrid->grid.replicates);
      for (const auto& o : file_ov) h += "\x1f" + o.origin();
      char b[24];
      std::snprintf(b, sizeof b, "%016llx", (unsigned long long)derive_seed(0xf1e1d6ULL, h));
      s.study_hash = b;
      return s;
    }
  }
  if (study) {
    if (root.has_table("sweep"))
      rt->fail("study", "this file has its own [sweep]: remove one of the two");
    fs::path sp(*study);
    if (sp.is_relative()) sp = fs::path(dir) / sp;
    try {
      s.sweep = load_sweep(sp.lexically_normal().string(), all);
    } catch (const InputError& e) {
      rt->fail("study", e.what());
    }
  } else {
    if (!root.has_table("sweep")) root.fail("sweep", "give a [sweep] section, or regress.study naming a sweep file");
    s.sweep = parse_sweep_section(root, text, path, dir, all);
  }
  root.check_unused();
  if (replicates) s.sweep.replicates = *replicates;
  s.command_line_overrides = overrides.size();
  s.study_hash = hash_of(s.sweep, s.sweep.overrides.size() - overrides.size());
  return s;
}

std::string regress_fingerprint(const RegressSpec& spec) {
  char b[24];
  if (spec.fieldgrid) {
    std::snprintf(b, sizeof b, "%016llx",
                  (unsigned long long)derive_seed(0x5ba4d5ULL, spec.text + '\x1f' + spec.fieldgrid->ms.base.text +
                                                                   "\x1freplicates=" +
                                                                   std::to_string(spec.fieldgrid->grid.replicates)));
    return b;
  }
  std::snprintf(b, sizeof b, "%016llx",
                (unsigned long long)derive_seed(0x5ba4d5ULL, spec.text + '\x1f' + sweep_fingerprint(spec.sweep) +
                                                                 "\x1freplicates=" +
                                                                 std::to_string(spec.sweep.replicates)));
  return b;
}

// ---------------------------------------------------------------- running

Baseline baseline_from_results(const RegressSpec& spec, const SweepPlan& plan, const Table& results,
                               const std::string& starsim_version) {
  Baseline b;
  b.study = fs::path(spec.file).filename().string();
  {
    // The study file relative to the baseline's folder.
    const fs::path rel = fs::path(spec.file).lexically_normal().lexically_relative(
        fs::path(spec.baseline_file).lexically_normal().parent_path());
    if (!rel.empty()) b.study = rel.generic_string();
  }
  b.starsim_version = starsim_version;
  b.study_hash = spec.study_hash;
  b.replicates = spec.sweep.replicates;
  const std::size_t P = results.column("point"), R = results.column("run"), A = results.column("axis"),
                    M = results.column("method"), K = results.column("metric"), U = results.column("unit"),
                    X = results.column("mean"), S = results.column("stderr"), N = results.column("n");
  for (std::size_t i = 0; i < results.rows(); ++i) {
    BaselineRow r;
    r.point = point_name(plan.points[std::size_t(results.integer(i, P))]);
    r.run = results.text(i, R);
    r.axis = results.text(i, A);
    r.method = results.text(i, M);
    r.metric = results.text(i, K);
    r.unit = results.text(i, U);
    r.mean = results.real(i, X);
    r.stderr_ = results.real(i, S);
    r.n = results.integer(i, N);
    b.rows.push_back(std::move(r));
  }
  return b;
}

Baseline baseline_from_fieldgrid(const RegressSpec& spec, const FieldGridResults& r, const std::string& starsim_version) {
  Baseline b = baseline_from_results(spec, SweepPlan{}, Table("results", {{"point", "", io::ColumnType::Integer},
                                                                         {"run", "", io::ColumnType::Text},
                                                                         {"axis", "", io::ColumnType::Text},
                                                                         {"method", "", io::ColumnType::Text},
                                                                         {"metric", "", io::ColumnType::Text},
                                                                         {"unit", "", io::ColumnType::Text},
                                                                         {"mean", "", io::ColumnType::Real},
                                                                         {"stderr", "", io::ColumnType::Real},
                                                                         {"n", "", io::ColumnType::Integer}}),
                                     starsim_version);
  b.replicates = spec.fieldgrid->grid.replicates;
  // Mean and standard error over replicates of each grid mean, in the results' order.
  struct Acc {
    std::vector<double> v;
  };
  std::vector<std::pair<std::string, Acc>> order;  // key -> values
  std::map<std::string, std::size_t> index;
  auto push = [&](const std::string& policy, const std::string& method, analysis::Axis a, GridMetric m, double v) {
    const std::string key = policy + '\x1f' + method + '\x1f' + analysis::axis_name(a) + '\x1f' + metric_name(m);
    auto it = index.find(key);
    if (it == index.end()) it = index.emplace(key, order.size()).first, order.push_back({key, {}});
    order[it->second].second.v.push_back(v);
  };
  for (const auto& m : r.replicate_means) {
    if (m.policy == "none") {
      for (const char* pol : {"centre", "point", "field"}) push(pol, "none", m.axis, m.metric, m.before);
    } else {
      push(m.policy, m.method, m.axis, m.metric, m.after);
    }
  }
  for (const auto& [key, acc] : order) {
    BaselineRow row;
    std::vector<std::string> f;
    std::size_t start = 0;
    for (std::size_t i = 0; i <= key.size(); ++i)
      if (i == key.size() || key[i] == '\x1f') f.push_back(key.substr(start, i - start)), start = i + 1;
    row.point = "grid";
    row.run = f[0];
    row.method = f[1];
    row.axis = f[2];
    row.metric = f[3] == "std_dx" ? "std_dx" : f[3] == "rms" ? "rms_error" : "sigma_error";
    row.unit = "px";
    const double n = double(acc.v.size());
    double sum = 0;
    for (double v : acc.v) sum += v;
    row.mean = sum / n;
    double ss = 0;
    for (double v : acc.v) ss += (v - row.mean) * (v - row.mean);
    row.stderr_ = acc.v.size() > 1 ? std::sqrt(ss / (n - 1) / n) : kNaN;
    row.n = std::int64_t(acc.v.size());
    b.rows.push_back(std::move(row));
  }
  return b;
}

SweepPlan plan_regress(const RegressSpec& spec, const std::function<bool(std::size_t)>& load) {
  if (spec.fieldgrid) {  // no sweep points: the grid runs whole; requirements name policies as runs
    for (const auto& req : spec.requirements) {
      auto bad = [&](const std::string& key, const std::string& why) {
        const auto it = req.at.find(key);
        throw InputError((it != req.at.end() ? it->second : req.where + ": key 'regress.require." + key + "'") + ": " +
                         why);
      };
      if (req.point != "*" && req.point != "grid") bad("point", "a field-grid study has the one point 'grid'");
      if (req.run != "*" && req.run != "centre" && req.run != "point" && req.run != "field")
        bad("run", "a field-grid study's runs are its policies: centre, point, field");
      const auto& ms = spec.fieldgrid->methods;
      if (req.method != "*" && req.method != "none" && std::find(ms.begin(), ms.end(), req.method) == ms.end())
        bad("method", "'" + req.method + "' is not a method of the field grid");
    }
    return SweepPlan{};
  }
  SweepPlan plan = plan_sweep(spec.sweep, load);
  if (load) return plan;
  for (const auto& req : spec.requirements) {
    auto bad = [&](const std::string& key, const std::string& why) {
      const auto it = req.at.find(key);
      throw InputError((it != req.at.end() ? it->second : req.where + ": key 'regress.require." + key + "'") + ": " + why);
    };
    bool point = req.point == "*", run = req.run == "*";
    for (const auto& pt : plan.points) {
      point = point || req.point == point_name(pt);
      for (const auto& r : pt.scenario.runs) run = run || r.name == req.run;
    }
    if (!point) bad("point", "the study has no point '" + req.point + "' (points are keys like " +
                                 "'" + point_name(plan.points[0]) + "'" + ")");
    if (!run) bad("run", "the study runs no run named '" + req.run + "'");
    if (req.method != "*" && req.method != "none") {
      const auto& ms = plan.points[0].scenario.compensation.methods;
      if (std::find(ms.begin(), ms.end(), req.method) == ms.end()) {
        std::string list;
        for (const auto& m : ms) list += (list.empty() ? "" : ", ") + m;
        bad("method", "'" + req.method + "' is not a method of the study (none, *, " + list + ")");
      }
    }
  }
  return plan;
}

Baseline run_study(const RegressSpec& spec, const SweepPlan& plan, const std::string& starsim_version,
                   const Monitor& monitor) {
  if (spec.fieldgrid) return baseline_from_fieldgrid(spec, compute_fieldgrid(*spec.fieldgrid, monitor), starsim_version);
  std::atomic<std::uint64_t> done{0};
  const std::uint64_t total = plan.tasks.size();
  Monitor tasks;  // warnings, and the tasks' positions as a heartbeat of "tasks" (Ctrl-C within a position)
  tasks.on_warning = monitor.on_warning;
  tasks.on_progress = [&](std::string_view, std::uint64_t, std::uint64_t) { monitor.progress("tasks", done.load(), total); };
  const SweepExperiment e(plan, tasks);
  monitor.progress("tasks", 0, total);
  const CommitFn<SweepExperiment> commit = [&](std::size_t, TaskResult&) {
    monitor.progress("tasks", done.fetch_add(1) + 1, total);
  };
  const SweepResults r = run_experiment(e, commit);
  for (const auto& n : r.notes) monitor.note(n);
  return baseline_from_results(spec, plan, r.results, starsim_version);
}

// ---------------------------------------------------------------- the file

std::string BaselineRow::where() const {
  return (point == "base" ? std::string() : point + " ") + run + " " + axis + " " + method;
}

const BaselineRow* Baseline::find(const std::string& point, const std::string& run, const std::string& axis,
                                  const std::string& method, const std::string& metric) const {
  for (const auto& r : rows)
    if (r.point == point && r.run == run && r.axis == axis && r.method == method && r.metric == metric) return &r;
  return nullptr;
}

std::string baseline_toml(const Baseline& b) {
  std::ostringstream o;
  o << "# Baseline of " << b.study << ": mean, standard error (stderr) and number of replicates (n) of every\n"
    << "# number the study computes. Written by `starsim regress --update`, which prints the diff of every\n"
    << "# changed number for review; nothing else writes it. Do not edit by hand.\n"
    << "[baseline]\n"
    << "study = " << quoted(b.study) << "\n"
    << "starsim_version = " << quoted(b.starsim_version) << "\n"
    << "study_hash = " << quoted(b.study_hash) << "\n"
    << "replicates = " << b.replicates << "\n"
    << "rows = [\n";
  for (const auto& r : b.rows)
    o << "  { point = " << quoted(r.point) << ", run = " << quoted(r.run) << ", axis = " << quoted(r.axis)
      << ", method = " << quoted(r.method) << ", metric = " << quoted(r.metric) << ", unit = " << quoted(r.unit)
      << ", mean = " << exact(r.mean) << ", stderr = " << exact(r.stderr_) << ", n = " << r.n << " },\n";
  o << "]\n";
  return o.str();
}

Baseline parse_baseline(const std::string& text, const std::string& file) {
  const toml::table doc = scene::parse_toml(text, file);
  const ParamTable root(doc, file);
  root.set_driver("starsim regress", {"baseline"});
  if (!root.has_table("baseline")) root.fail("baseline", "not a starsim baseline (no [baseline] section)");
  const ParamTable t = root.sub("baseline");
  Baseline b;
  b.file = file;
  auto need = [&](const ParamTable& x, const char* key) {
    const auto v = x.opt_string(key);
    if (!v) x.fail(key, "missing (rewrite the file with `starsim regress --update`)");
    return *v;
  };
  b.study = need(t, "study");
  b.starsim_version = need(t, "starsim_version");
  b.study_hash = need(t, "study_hash");
  b.replicates = int(t.get_int_in("replicates", 0, 1, 1000));
  if (!t.has("rows")) t.fail("rows", "missing");
  std::set<std::string> seen;
  for (const auto& r : t.tables("rows")) {
    BaselineRow row;
    row.point = need(r, "point");
    row.run = need(r, "run");
    row.axis = need(r, "axis");
    row.method = need(r, "method");
    row.metric = need(r, "metric");
    if (!is_metric(row.metric)) r.fail("metric", "'" + row.metric + "' is not a metric (" + metric_list() + ")");
    row.unit = need(r, "unit");
    const auto num = [&](const char* key) {  // nan allowed: a metric undefined at this point
      const auto v = r.opt_real(key);
      if (!v) r.fail(key, "missing");
      return *v;
    };
    row.mean = num("mean");
    row.stderr_ = num("stderr");
    row.n = r.get_int_in("n", 0, 0, 1000);
    // Consistency: a standard error is >= 0; a mean needs replicates (n = 0: both nan); a
    // standard error needs two of them.
    if (!std::isnan(row.stderr_) && !(row.stderr_ >= 0 && std::isfinite(row.stderr_)))
      r.fail("stderr", "must be >= 0 and finite, or nan");
    if (std::isinf(row.mean)) r.fail("mean", "must be finite, or nan");
    if (row.n == 0 && !std::isnan(row.mean)) r.fail("n", "is 0 beside a mean: a mean needs n >= 1 (or mean = nan)");
    if (row.n < 2 && std::isfinite(row.stderr_) && row.stderr_ > 0)
      r.fail("n", "is " + std::to_string(row.n) + " beside a standard error: one needs n >= 2");
    const std::string k = row.point + '\0' + row.run + '\0' + row.axis + '\0' + row.method + '\0' + row.metric;
    if (!seen.insert(k).second) r.fail("metric", "this number is listed twice");
    b.rows.push_back(std::move(row));
  }
  root.check_unused();
  return b;
}

Baseline load_baseline(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw InputError(path + ": no baseline yet: make it with `starsim regress --update` and review it");
  return parse_baseline(scene::read_scenario_text(path), path);
}

// ---------------------------------------------------------------- comparing

bool RegressReport::passed() const {
  for (const auto& r : requirements)
    if (!r.ok()) return false;
  return statistics_ok();
}

void check_baseline(const RegressSpec& spec, const Baseline& base) {
  if (base.study_hash != spec.study_hash)
    throw InputError(base.file + ": key 'baseline.study_hash': the baseline was made from another form of " + spec.file +
                     " (hash " + base.study_hash + ", the study's is now " + spec.study_hash +
                     "): review the change and run `starsim regress --update " + spec.file + "`");
}

RegressReport compare_baseline(const RegressSpec& spec, const Baseline& base, const Baseline& now) {
  check_baseline(spec, base);
  RegressReport rep;
  rep.name = spec.name;
  rep.file = spec.file;
  if (base.starsim_version != now.starsim_version)
    rep.notes.push_back("baseline made by starsim " + base.starsim_version + ", compared with " + now.starsim_version);
  if (spec.command_line_overrides) {
    std::string o;
    for (std::size_t i = spec.sweep.overrides.size() - spec.command_line_overrides; i < spec.sweep.overrides.size(); ++i)
      o += (o.empty() ? "" : " ") + spec.sweep.overrides[i].origin();
    rep.notes.push_back("compared with command-line overrides: " + o);
  }
  auto compared = [&](const std::string& m) { return std::find(spec.compare.begin(), spec.compare.end(), m) != spec.compare.end(); };
  std::vector<const BaselineRow*> rows;
  for (const auto& r : base.rows)
    if (compared(r.metric)) rows.push_back(&r);
  const double K = double(std::max<std::size_t>(1, rows.size()));
  const double tail = spec.sides == Sides::Two ? spec.alpha / (2.0 * K) : spec.alpha / K;
  const double z80 = normal_quantile(0.8);
  for (const BaselineRow* b : rows) {
    Comparison c;
    c.base = *b;
    const BaselineRow* n = now.find(b->point, b->run, b->axis, b->method, b->metric);
    const double se_b = std::isfinite(b->stderr_) ? b->stderr_ : 0.0;
    const double floor = std::max(spec.tolerance_abs, spec.tolerance_rel * std::abs(b->mean));
    if (!n) {
      // Undefined now in every replicate. When it was undefined in some of the
      // baseline's replicates too (a fit the data support only sometimes),
      // its absence is Monte Carlo, not a regression.
      c.status = b->n < base.replicates ? "ok" : "missing";
      if (c.ok()) {
        c.tested = false;
        rep.intermittent.push_back(b->metric + " " + b->where());
      }
      c.now = c.diff = kNaN;
    } else {
      c.now = n->mean;
      c.now_se = n->stderr_;
      c.now_n = n->n;
    }
    if (n && base.replicates >= 2 && (b->n < 2 || n->n < 2)) {
      // Defined in fewer than 2 replicates on one side: no standard error to
      // test against (the floors are for studies without replicates).
      c.status = "ok";
      c.diff = n->mean - b->mean;
      c.tested = false;
      rep.intermittent.push_back(b->metric + " " + b->where());
    } else if (n) {
      const double se_n = std::isfinite(n->stderr_) ? n->stderr_ : 0.0;
      c.se = std::sqrt(se_b * se_b + se_n * se_n);
      const double vb = b->n > 1 ? std::pow(se_b, 4) / double(b->n - 1) : 0.0;
      const double vn = n->n > 1 ? std::pow(se_n, 4) / double(n->n - 1) : 0.0;
      c.nu = vb + vn > 0 ? std::pow(c.se, 4) / (vb + vn) : std::numeric_limits<double>::infinity();  // Welch 1947
      c.critical = c.se > 0 ? student_t_quantile(1.0 - tail, c.nu) : 0.0;
      c.tolerance = std::max(c.critical * c.se, floor);
      if (std::isnan(b->mean) && std::isnan(n->mean)) {
        c.status = "ok";
        c.diff = 0;
      } else if (std::isnan(b->mean) || std::isnan(n->mean)) {
        c.status = "nan";
        c.diff = kNaN;
      } else {
        c.diff = n->mean - b->mean;
        const bool out = spec.sides == Sides::Two ? std::abs(c.diff) > c.tolerance : c.diff > c.tolerance;
        c.status = out ? "outside" : "ok";
        c.z = c.se > 0 ? c.diff / c.se : (c.diff == 0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), c.diff));
      }
    }
    // A rerun of the baseline's size: se of the difference sqrt(2) se_b,
    // nu = 2 (n - 1); shift found with 80% power (one-sided approximation).
    const double s2 = std::sqrt(2.0) * se_b;
    const double crit = s2 > 0 ? student_t_quantile(1.0 - tail, b->n > 1 ? 2.0 * double(b->n - 1) : 1.0) : 0.0;
    c.detectable = std::max((crit + z80) * s2, floor);
    ++rep.compared;
    if (!c.ok()) ++rep.outside;
    rep.rows.push_back(std::move(c));
  }
  for (const auto& n : now.rows)
    if (compared(n.metric) && !base.find(n.point, n.run, n.axis, n.method, n.metric))
      rep.new_numbers.push_back(n.metric + " " + n.where());
  // Requirements, on the current numbers.
  for (const auto& req : spec.requirements) {
    RequirementCheck ch;
    ch.req = req;
    bool first = true;
    for (const auto& n : now.rows) {
      if (n.metric != req.metric) continue;
      if (req.method == "*" ? n.method == "none" : n.method != req.method) continue;
      if ((req.run != "*" && n.run != req.run) || (req.axis != "*" && n.axis != req.axis) ||
          (req.point != "*" && n.point != req.point))
        continue;
      double v = n.mean;
      if (req.kind == Requirement::Kind::ImprovementMin) {
        const BaselineRow* none = now.find(n.point, n.run, n.axis, "none", n.metric);
        v = none && none->mean > 0 ? 100.0 * (1.0 - n.mean / none->mean) : kNaN;
      }
      if (std::isnan(v)) continue;
      ++ch.rows;
      const bool ok = req.kind == Requirement::Kind::Max ? v <= req.limit : v >= req.limit;
      const bool worse = first || (req.kind == Requirement::Kind::Max ? v > ch.worst : v < ch.worst);
      if (worse) ch.worst = v, ch.worst_where = n.where(), first = false;
      if (!ok)
        ch.failures.push_back(n.where() + ": " + g(v) + (req.kind == Requirement::Kind::ImprovementMin ? "%" : "") +
                              (req.kind == Requirement::Kind::Max ? " > " : " < ") + g(req.limit));
    }
    if (ch.rows == 0)
      throw InputError(req.where + ": requirement '" + req.text +
                       "' matches no number of the study (check metric, method, run, axis, point)");
    rep.requirements.push_back(std::move(ch));
  }
  return rep;
}

// ---------------------------------------------------------------- reporters

namespace {

std::string signed_g(double v) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%+.3g", v);
  return b;
}

std::string failure_table(const RegressReport& r, std::size_t max_rows) {
  std::ostringstream o;
  o << "| metric | where | baseline | now | difference | tolerance | z |\n|---|---|---:|---:|---:|---:|---:|\n";
  std::vector<const Comparison*> bad;
  for (const auto& c : r.rows)
    if (!c.ok()) bad.push_back(&c);
  // The largest departures first.
  std::stable_sort(bad.begin(), bad.end(), [](const Comparison* a, const Comparison* b) {
    const double za = std::isnan(a->z) || a->status != "outside" ? 1e300 : std::abs(a->z);
    const double zb = std::isnan(b->z) || b->status != "outside" ? 1e300 : std::abs(b->z);
    return za > zb;
  });
  for (std::size_t i = 0; i < bad.size() && i < max_rows; ++i) {
    const Comparison& c = *bad[i];
    std::string diff = signed_g(c.diff);
    if (std::isfinite(c.diff) && c.base.mean != 0) diff += " (" + signed_g(100.0 * c.diff / std::abs(c.base.mean)) + "%)";
    o << "| " << c.base.metric << " | " << c.base.where() << " | " << g(c.base.mean) << " | "
      << (c.status == "missing" ? std::string("missing") : g(c.now)) << " | " << diff << " | " << g(c.tolerance, 3)
      << " | " << (c.status == "outside" ? (std::isinf(c.z) ? std::string("inf") : g(c.z, 3)) : c.status) << " |\n";
  }
  if (bad.size() > max_rows) o << "| ... " << (bad.size() - max_rows) << " more | | | | | | |\n";
  return o.str();
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') o += ' ';
        else o += c;
    }
  }
  return o;
}

std::string stat_line(const RegressReport& r) {
  return std::to_string(r.compared - r.outside) + " of " + std::to_string(r.compared) +
         " numbers within the statistical tolerance";
}

}  // namespace

std::string regress_text(const RegressReport& r) {
  std::ostringstream o;
  std::size_t req_failed = 0;
  for (const auto& q : r.requirements) req_failed += !q.ok();
  o << (r.passed() ? "PASS " : "FAIL ") << r.name << ": " << stat_line(r) << ", " << (r.requirements.size() - req_failed)
    << " of " << r.requirements.size() << " requirements hold (" << r.file << ")\n";
  for (const auto& n : r.notes) o << "  note: " << n << "\n";
  if (!r.statistics_ok()) o << "\n" << failure_table(r, 40) << "\n";
  for (const auto& q : r.requirements)
    if (!q.ok()) {
      o << "  requirement failed: " << q.req.text << " (" << q.req.where << ")\n";
      for (std::size_t i = 0; i < q.failures.size() && i < 10; ++i) o << "    " << q.failures[i] << "\n";
      if (q.failures.size() > 10) o << "    ... " << (q.failures.size() - 10) << " more\n";
    }
  if (!r.intermittent.empty())
    o << "  note: " << r.intermittent.size() << " numbers defined in only some replicates (fewer than 2 on one side, "
      << "or none now) are not tested, e.g. " << r.intermittent.front() << "\n";
  if (!r.new_numbers.empty())
    o << "  note: " << r.new_numbers.size() << " numbers are not in the baseline (not compared), e.g. "
      << r.new_numbers.front() << "\n";
  return o.str();
}

std::string detectable_text(const RegressReport& r) {
  std::map<std::string, std::vector<std::pair<double, double>>> by;  // metric -> (tolerance, detectable) relative
  std::vector<std::string> order;
  for (const auto& c : r.rows) {
    if (!c.tested || !std::isfinite(c.base.mean) || c.base.mean == 0) continue;
    if (!by.count(c.base.metric)) order.push_back(c.base.metric);
    by[c.base.metric].push_back({c.tolerance / std::abs(c.base.mean), c.detectable / std::abs(c.base.mean)});
  }
  std::ostringstream o;
  o << "| metric | numbers | median tolerance | smallest detectable shift (80% power): median | best |\n"
       "|---|---:|---:|---:|---:|\n";
  for (const auto& m : order) {
    auto v = by[m];
    std::vector<double> tol, det;
    for (const auto& [t, d] : v) tol.push_back(t), det.push_back(d);
    std::sort(tol.begin(), tol.end());
    std::sort(det.begin(), det.end());
    o << "| " << m << " | " << v.size() << " | " << g(100 * tol[tol.size() / 2], 2) << "% | "
      << g(100 * det[det.size() / 2], 2) << "% | " << g(100 * det.front(), 2) << "% |\n";
  }
  return o.str();
}

std::string baseline_diff(const Baseline& old, const Baseline& now) {
  std::ostringstream o;
  std::size_t changed = 0;
  for (const auto& n : now.rows) {
    const BaselineRow* b = old.find(n.point, n.run, n.axis, n.method, n.metric);
    if (!b) {
      o << "+ " << n.metric << " " << n.where() << ": " << g(n.mean, 6) << " +- " << g(n.stderr_, 2) << "\n";
      ++changed;
      continue;
    }
    const auto same = [](double a, double c) { return a == c || (std::isnan(a) && std::isnan(c)); };
    if (same(b->mean, n.mean) && same(b->stderr_, n.stderr_) && b->n == n.n) continue;
    ++changed;
    const double se = std::sqrt(std::pow(std::isfinite(b->stderr_) ? b->stderr_ : 0, 2) +
                                std::pow(std::isfinite(n.stderr_) ? n.stderr_ : 0, 2));
    o << "~ " << n.metric << " " << n.where() << ": " << g(b->mean, 6) << " -> " << g(n.mean, 6);
    if (std::isfinite(b->mean) && std::isfinite(n.mean)) {
      o << " (" << signed_g(n.mean - b->mean);
      if (b->mean != 0) o << ", " << signed_g(100.0 * (n.mean - b->mean) / std::abs(b->mean)) << "%";
      if (se > 0) o << ", z " << g((n.mean - b->mean) / se, 3);
      o << ")";
    }
    if (!same(b->stderr_, n.stderr_)) o << "; stderr " << g(b->stderr_, 3) << " -> " << g(n.stderr_, 3);
    if (b->n != n.n) o << "; n " << b->n << " -> " << n.n;
    o << "\n";
  }
  for (const auto& b : old.rows)
    if (!now.find(b.point, b.run, b.axis, b.method, b.metric)) {
      o << "- " << b.metric << " " << b.where() << ": " << g(b.mean, 6) << "\n";
      ++changed;
    }
  if (!changed) return "";
  std::ostringstream head;
  head << changed << " of " << std::max(now.rows.size(), old.rows.size()) << " numbers changed"
       << (old.study_hash != now.study_hash ? " (the study itself changed)" : "") << ":\n";
  return head.str() + o.str();
}

std::string junit_xml(const std::vector<RegressReport>& reports) {
  std::size_t tests = 0, failures = 0;
  for (const auto& r : reports) {
    tests += 1 + r.requirements.size();
    failures += !r.statistics_ok();
    for (const auto& q : r.requirements) failures += !q.ok();
  }
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"starsim regress\" tests=\"" << tests
    << "\" failures=\"" << failures << "\">\n";
  for (const auto& r : reports) {
    std::size_t f = !r.statistics_ok();
    for (const auto& q : r.requirements) f += !q.ok();
    o << "  <testsuite name=\"" << xml_escape(r.name) << "\" tests=\"" << 1 + r.requirements.size()
      << "\" failures=\"" << f << "\" file=\"" << xml_escape(r.file) << "\">\n";
    o << "    <testcase classname=\"regress." << xml_escape(r.name) << "\" name=\"statistical comparison\"";
    if (r.statistics_ok()) {
      o << "/>\n";
    } else {
      o << ">\n      <failure message=\"" << xml_escape(stat_line(r)) << "\">" << xml_escape(failure_table(r, 200))
        << "</failure>\n    </testcase>\n";
    }
    for (const auto& q : r.requirements) {
      o << "    <testcase classname=\"regress." << xml_escape(r.name) << "\" name=\"requirement: "
        << xml_escape(q.req.text) << "\"";
      if (q.ok()) {
        o << "/>\n";
        continue;
      }
      std::string body;
      for (const auto& x : q.failures) body += x + "\n";
      o << ">\n      <failure message=\"" << xml_escape(std::to_string(q.failures.size()) + " of " +
                                               std::to_string(q.rows) + " numbers fail")
        << "\">" << xml_escape(body) << "</failure>\n    </testcase>\n";
    }
    o << "  </testsuite>\n";
  }
  o << "</testsuites>\n";
  return o.str();
}

}  // namespace starsim::study
