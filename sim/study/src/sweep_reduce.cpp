// reduce(): tasks -> collected tables and generated findings (sweep_run.h).
//
// Statistics over the replicates of a point: mean, standard error
// std / sqrt(n) (n - 1 in the std; NaN for n = 1), n = finite values.
// A difference d = a - b between two means is significant when
//   |d| > 2 sqrt(se_a^2 + se_b^2)  and  |d| > 1% of the uncorrected value
// (the second guard keeps single-replicate sweeps, se unknown, from calling
// float-level ties). Findings follow the first axis, one slice per
// combination of the other axes (grid), or along the points (zip).
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "starsim/analysis/compensation_methods.h"
#include "starsim/study/sweep_run.h"
#include "sweep_detail.h"

namespace starsim::study {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Stat {
  double mean = kNaN, se = kNaN;
  std::int64_t n = 0;
};

Stat stat(const std::vector<double>& v) {
  Stat s;
  double sum = 0;
  for (double x : v)
    if (std::isfinite(x)) sum += x, ++s.n;
  if (!s.n) return s;
  s.mean = sum / double(s.n);
  if (s.n > 1) {
    double ss = 0;
    for (double x : v)
      if (std::isfinite(x)) ss += (x - s.mean) * (x - s.mean);
    s.se = std::sqrt(ss / double(s.n - 1)) / std::sqrt(double(s.n));
  }
  return s;
}

using Key = std::tuple<std::size_t, std::string, std::string, std::string, std::string>;  // point, run, axis, method, metric

std::string pct(double f) {
  char b[32];
  std::snprintf(b, sizeof b, "%+.0f%%", 100.0 * f);
  return b;
}

int significant(const Stat& a, const Stat& b, double scale) {
  return detail::significant_difference(a.mean, a.se, b.mean, b.se, scale);
}

std::vector<Column> axis_columns(const SweepSpec& spec) {
  std::vector<Column> c;
  for (const auto& a : spec.axes) c.push_back({a.key, "", a.is_numeric() ? ColumnType::Real : ColumnType::Text});
  return c;
}

std::vector<Cell> axis_cells(const SweepSpec& spec, const SweepPoint& pt) {
  std::vector<Cell> c;
  for (std::size_t a = 0; a < spec.axes.size(); ++a) {
    if (spec.axes[a].is_numeric()) c.emplace_back(spec.axes[a].numeric[pt.value[a]]);
    else c.emplace_back(spec.axes[a].display(pt.value[a]));
  }
  return c;
}

// points.csv: one row per point with its axis values.
Table points_table(const SweepPlan& plan) {
  std::vector<Column> cols{{"point", "", ColumnType::Integer}, {"label", "", ColumnType::Text}};
  for (const auto& c : axis_columns(plan.spec)) cols.push_back(c);
  cols.push_back({"key", "", ColumnType::Text});
  Table points("points", cols);
  for (const auto& pt : plan.points) {
    std::vector<Cell> row{std::int64_t(pt.index), pt.label};
    for (auto& c : axis_cells(plan.spec, pt)) row.push_back(c);
    row.emplace_back(pt.key);
    points.add_row(std::move(row));
  }
  return points;
}

// raw: every task's metric rows, with the tasks' notes.
Table raw_table(const SweepPlan& plan, const std::vector<TaskResult>& tasks, const std::vector<Column>& metric_cols,
                std::vector<std::string>& notes) {
  std::vector<Column> cols{{"point", "", ColumnType::Integer}, {"replicate", "", ColumnType::Integer},
                           {"seed", "", ColumnType::Integer},  {"run", "", ColumnType::Text},
                           {"axis", "", ColumnType::Text},     {"method", "", ColumnType::Text}};
  cols.insert(cols.end(), metric_cols.begin(), metric_cols.end());
  Table raw("raw", cols);
  for (std::size_t k = 0; k < tasks.size(); ++k) {
    const SweepTask& task = plan.tasks[k];
    const Table& m = tasks[k].metrics;
    for (std::size_t r = 0; r < m.rows(); ++r) {
      std::vector<Cell> row{std::int64_t(task.point), std::int64_t(task.replicate), std::int64_t(task.seed)};
      for (const auto& c : m.row(r)) row.push_back(c);
      raw.add_row(std::move(row));
    }
    for (const auto& n : tasks[k].notes)
      notes.push_back("point " + plan.points[task.point].label + " replicate " + std::to_string(task.replicate) +
                      ": " + n);
  }
  return raw;
}

// results: statistics over the replicates of each point, also kept in `stats`.
Table results_table(const SweepPlan& plan, const std::vector<TaskResult>& tasks, const std::vector<Column>& metric_cols,
                    std::map<Key, Stat>& stats) {
  std::vector<Column> cols{{"point", "", ColumnType::Integer}, {"label", "", ColumnType::Text}};
  for (const auto& c : axis_columns(plan.spec)) cols.push_back(c);
  for (const char* n : {"run", "axis", "method", "metric", "unit"}) cols.push_back({n, "", ColumnType::Text});
  cols.push_back({"mean", "", ColumnType::Real});
  cols.push_back({"stderr", "", ColumnType::Real});
  cols.push_back({"n", "", ColumnType::Integer});
  Table results("results", cols);
  std::size_t k = 0;
  for (const auto& pt : plan.points) {
    std::vector<std::tuple<std::string, std::string, std::string>> order;
    std::map<std::tuple<std::string, std::string, std::string>, std::vector<std::vector<double>>> values;
    for (; k < tasks.size() && plan.tasks[k].point == pt.index; ++k) {
      const Table& m = tasks[k].metrics;
      for (std::size_t r = 0; r < m.rows(); ++r) {
        const auto key = std::make_tuple(m.text(r, 0), m.text(r, 1), m.text(r, 2));
        auto& v = values[key];
        if (v.empty()) {
          order.push_back(key);
          v.resize(metric_cols.size());
        }
        for (std::size_t c = 0; c < metric_cols.size(); ++c) v[c].push_back(m.real(r, 3 + c));
      }
    }
    for (const auto& key : order) {
      const auto& v = values[key];
      for (std::size_t c = 0; c < metric_cols.size(); ++c) {
        const Stat s = stat(v[c]);
        if (!s.n) continue;
        stats[{pt.index, std::get<0>(key), std::get<1>(key), std::get<2>(key), metric_cols[c].name}] = s;
        std::vector<Cell> row{std::int64_t(pt.index), pt.label};
        for (auto& cell : axis_cells(plan.spec, pt)) row.push_back(cell);
        for (const std::string& t : {std::get<0>(key), std::get<1>(key), std::get<2>(key), metric_cols[c].name,
                                     metric_cols[c].unit})
          row.emplace_back(t);
        row.emplace_back(s.mean);
        row.emplace_back(s.se);
        row.emplace_back(s.n);
        results.add_row(std::move(row));
      }
    }
  }
  return results;
}

// Slices: points grouped by the values of axes 1.., ordered along axis 0.
std::vector<std::pair<std::string, std::vector<std::size_t>>> slices_of(const SweepPlan& plan) {
  const SweepSpec& spec = plan.spec;
  std::vector<std::pair<std::string, std::vector<std::size_t>>> slices;
  std::map<std::vector<std::size_t>, std::size_t> where;
  for (const auto& pt : plan.points) {
    std::vector<std::size_t> rest;
    std::string label;
    if (spec.mode == SweepMode::Grid)
      for (std::size_t a = 1; a < spec.axes.size(); ++a) {
        rest.push_back(pt.value[a]);
        label += (label.empty() ? "" : ", ") + spec.axes[a].name() + "=" + spec.axes[a].display(pt.value[a]);
      }
    auto it = where.find(rest);
    if (it == where.end()) {
      it = where.emplace(rest, slices.size()).first;
      slices.push_back({label, {}});
    }
    slices[it->second].second.push_back(pt.index);
  }
  return slices;
}

// The findings of one slice, run, axis and metric: what they share.
struct Slice {
  const SweepPlan& plan;
  const std::map<Key, Stat>& stats;
  Table& findings;
  const std::string &slice, &run, &axis, &metric;
  const std::vector<std::size_t>& pts;

  Stat get(std::size_t p, const std::string& m) const {
    const auto it = stats.find({p, run, axis, m, metric});
    return it == stats.end() ? Stat{} : it->second;
  }
  std::string at(std::size_t p) const {
    const SweepAxis& ax0 = plan.spec.axes[0];
    return ax0.name() + "=" + ax0.display(plan.points[p].value[0]);
  }
  void add(const std::string& kind, const std::string& m, const std::string& other, std::size_t a, std::size_t b,
           const std::string& text) const {
    const std::string what = run + " (" + axis + "), " + metric + (slice.empty() ? "" : " [" + slice + "]");
    findings.add_row({kind, slice, run, axis, metric, m, other, at(a), at(b), what + ": " + text});
  }
};

// Where method m helps or hurts along the axis, and where that changes.
void verdict_findings(const Slice& sl, const std::string& m) {
  const auto& pts = sl.pts;
  std::vector<int> state;  // -1 helps, 0 neither, +1 hurts, 2 unknown
  for (std::size_t p : pts) {
    const Stat b = sl.get(p, "none"), a = sl.get(p, m);
    state.push_back(std::isfinite(a.mean) && std::isfinite(b.mean) ? significant(a, b, b.mean) : 2);
  }
  auto change = [&](std::size_t i) {
    const Stat b = sl.get(pts[i], "none"), a = sl.get(pts[i], m);
    return pct(a.mean / b.mean - 1.0);
  };
  bool all_help = true, all_hurt = true;
  for (int s : state) all_help = all_help && s == -1, all_hurt = all_hurt && s == 1;
  if (pts.size() > 1 && all_help)
    sl.add("helps_everywhere", m, "", pts.front(), pts.back(),
           m + " helps at every point (" + change(0) + " at " + sl.at(pts.front()) + ", " + change(pts.size() - 1) +
               " at " + sl.at(pts.back()) + ")");
  if (pts.size() > 1 && all_hurt)
    sl.add("hurts_everywhere", m, "", pts.front(), pts.back(), m + " hurts at every point");
  // Verdicts with hysteresis: "helps" needs a significant decrease;
  // "does not help" a significant increase or after >= before; a point
  // within the noise on the helping side keeps the previous verdict.
  // Likewise for "hurts". A change is reported between the last point
  // of the old verdict and the first of the new one; a method that
  // stops helping and starts hurting at the same point is one finding
  // (helps_to_hurts; likewise hurts_to_helps).
  struct Change {
    std::string kind;
    std::size_t last, first;
  };
  std::vector<Change> changes;
  auto diff = [&](std::size_t i) {
    return sl.get(pts[i], m).mean - sl.get(pts[i], "none").mean;
  };
  auto track = [&](bool hurting) {
    int cur = 0;  // 0 unknown, 1 yes, -1 no
    std::size_t last = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (state[i] == 2) continue;
      const double d = diff(i);
      const int sig = hurting ? state[i] : -state[i];          // +1: significant "yes"
      const bool other_side = hurting ? d <= 0 : d >= 0;       // on the "no" side of zero
      const int v = sig == 1 ? 1 : (sig == -1 || other_side) ? -1 : 0;
      if (v == 0) continue;
      if (cur != 0 && v != cur)
        changes.push_back({hurting ? (v == 1 ? "starts_hurting" : "stops_hurting")
                                   : (v == 1 ? "starts_helping" : "stops_helping"),
                           last, i});
      cur = v;
      last = i;
    }
  };
  track(false);
  track(true);
  auto between = [&](std::size_t a, std::size_t b) {
    return " between " + sl.at(pts[a]) + " (" + change(a) + ") and " + sl.at(pts[b]) + " (" + change(b) + ")";
  };
  std::vector<bool> merged(changes.size(), false);
  for (std::size_t i = 0; i < changes.size(); ++i) {
    if (merged[i]) continue;
    std::string kind = changes[i].kind, text;
    for (std::size_t j = i + 1; j < changes.size(); ++j) {
      const bool pair = (changes[i].kind == "stops_helping" && changes[j].kind == "starts_hurting") ||
                        (changes[i].kind == "starts_hurting" && changes[j].kind == "stops_helping") ||
                        (changes[i].kind == "stops_hurting" && changes[j].kind == "starts_helping") ||
                        (changes[i].kind == "starts_helping" && changes[j].kind == "stops_hurting");
      if (!pair || merged[j] || changes[j].first != changes[i].first) continue;
      merged[j] = true;
      const bool to_hurt = kind == "stops_helping" || kind == "starts_hurting";
      kind = to_hurt ? "helps_to_hurts" : "hurts_to_helps";
      // From the last point of the old verdict (the earlier of the two).
      changes[i].last = std::min(changes[i].last, changes[j].last);
      text = m + (to_hurt ? " stops helping and starts hurting" : " stops hurting and starts helping");
    }
    if (text.empty()) {
      std::string verb = kind;
      for (char& c : verb)
        if (c == '_') c = ' ';
      text = m + " " + verb;
    }
    sl.add(kind, m, "", pts[changes[i].last], pts[changes[i].first],
           text + between(changes[i].last, changes[i].first));
  }
}

// Where one method overtakes another (both judged by this metric).
void crossover_findings(const Slice& sl, const std::vector<std::string>& present) {
  const auto& pts = sl.pts;
  for (std::size_t i = 0; i < present.size(); ++i)
    for (std::size_t j = i + 1; j < present.size(); ++j) {
      int last = 0;
      std::size_t last_i = 0;
      for (std::size_t k = 0; k < pts.size(); ++k) {
        const Stat a = sl.get(pts[k], present[i]), b = sl.get(pts[k], present[j]);
        const int s = significant(a, b, sl.get(pts[k], "none").mean);
        if (s == 0) continue;
        if (last != 0 && s != last) {
          const std::string better0 = last < 0 ? present[i] : present[j], better1 = s < 0 ? present[i] : present[j];
          sl.add("crossover", present[i], present[j], pts[last_i], pts[k],
                 better1 + " overtakes " + better0 + " between " + sl.at(pts[last_i]) + " and " + sl.at(pts[k]));
        }
        last = s;
        last_i = k;
      }
    }
}

// The lowest method at each end of the axis.
void best_findings(const Slice& sl, const std::vector<std::string>& present) {
  const auto& pts = sl.pts;
  if (!present.empty() && pts.size() > 1) {
    auto best = [&](std::size_t p) {
      std::string b = "none";
      double v = sl.get(p, "none").mean;
      for (const auto& m : present) {
        const double x = sl.get(p, m).mean;
        if (std::isfinite(x) && (!std::isfinite(v) || x < v)) v = x, b = m;
      }
      return b;
    };
    const std::string b0 = best(pts.front()), b1 = best(pts.back());
    sl.add("best", b0, b1, pts.front(), pts.back(),
           "lowest at " + sl.at(pts.front()) + ": " + b0 + "; at " + sl.at(pts.back()) + ": " + b1);
  }
}

// findings.csv: per slice, plotted run and axis, and metric.
Table findings_table(const SweepPlan& plan, const std::map<Key, Stat>& stats) {
  const SweepSpec& spec = plan.spec;
  Table findings("findings", {{"kind", "", ColumnType::Text},
                              {"slice", "", ColumnType::Text},
                              {"run", "", ColumnType::Text},
                              {"axis", "", ColumnType::Text},
                              {"metric", "", ColumnType::Text},
                              {"method", "", ColumnType::Text},
                              {"other", "", ColumnType::Text},
                              {"from", "", ColumnType::Text},
                              {"to", "", ColumnType::Text},
                              {"text", "", ColumnType::Text}});
  if (spec.axes.empty()) return findings;  // one point: nothing varies, nothing to find along an axis
  std::set<std::tuple<std::string, std::string>> run_axes;
  std::vector<std::tuple<std::string, std::string>> run_axis_order;
  for (const auto& entry : stats) {
    const auto ra = std::make_tuple(std::get<1>(entry.first), std::get<2>(entry.first));
    bool plotted = false;
    for (const auto& r : spec.plot_runs) plotted = plotted || r == std::get<0>(ra);
    if (plotted && run_axes.insert(ra).second) run_axis_order.push_back(ra);
  }
  const std::vector<std::string> methods = analysis::compensation_method_names();
  for (const auto& slice_points : slices_of(plan))
    for (const auto& run_axis : run_axis_order)
      for (const std::string metric : {"std_dx", "sigma_error"}) {
        const Slice sl{plan, stats, findings, slice_points.first, std::get<0>(run_axis), std::get<1>(run_axis),
                       metric, slice_points.second};
        // The methods judged by this metric (compensation_methods.h: std(DX)
        // for step corrections, the position error's sigma for position ones).
        std::vector<std::string> present;
        for (const auto& m : methods) {
          if (const auto* d = analysis::find_compensation_method(m); !d || d->metric() != metric) continue;
          bool any = false;
          for (std::size_t p : sl.pts) any = any || std::isfinite(sl.get(p, m).mean);
          if (any) present.push_back(m);
        }
        for (const auto& m : present) verdict_findings(sl, m);
        crossover_findings(sl, present);
        best_findings(sl, present);
      }
  return findings;
}

}  // namespace

SweepResults reduce_sweep(const SweepPlan& plan, const std::vector<TaskResult>& tasks) {
  SweepResults out;
  out.points = points_table(plan);
  const Table* first = nullptr;
  for (const auto& t : tasks)
    if (t.metrics.columns().size()) {
      first = &t.metrics;
      break;
    }
  std::vector<Column> metric_cols;
  if (first)
    for (std::size_t c = 3; c < first->columns().size(); ++c) metric_cols.push_back(first->columns()[c]);
  out.raw = raw_table(plan, tasks, metric_cols, out.notes);
  std::map<Key, Stat> stats;
  out.results = results_table(plan, tasks, metric_cols, stats);
  out.findings = findings_table(plan, stats);
  return out;
}

}  // namespace starsim::study
