// Reporters of a sweep (sweep_run.h): Markdown summary, tables, plots. They
// read only the SweepResults tables.
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "starsim/analysis/compensation_methods.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/svg_raster.h"
#include "starsim/study/sweep_run.h"
#include "sweep_detail.h"

namespace starsim::study {

namespace {

// The report's rows: none, every method, then a given model file's.
const std::vector<std::string> kMethods = [] {
  std::vector<std::string> m{"none"};
  for (const auto& n : analysis::compensation_method_names()) m.push_back(n);
  m.push_back("model");
  return m;
}();

const char* colour(const std::string& m) {
  static const std::map<std::string, const char*> c{{"none", "#000000"},     {"polynomial", "#1f77b4"},
                                                    {"sine", "#ff7f0e"},     {"fourier", "#2ca02c"},
                                                    {"integrated", "#d62728"}, {"position", "#9467bd"},
                                                    {"fourier2d", "#8c564b"}};
  const auto it = c.find(m);
  return it == c.end() ? "#7f7f7f" : it->second;
}

const char* metric_title(const std::string& m) {
  if (m == "std_dx") return "std(DX)";
  if (m == "rms_error") return "RMS position error";
  if (m == "sigma_error") return "sigma of the position error";
  if (m == "s_curve") return "S-curve amplitude";
  if (m == "locked_fraction") return "locked-step fraction";
  if (m == "scatter_over_crb") return "centroid scatter / Cramer-Rao bound";
  if (m == "scatter") return "centroid scatter";
  if (m == "crb") return "Cramer-Rao bound";
  return m.c_str();
}

std::string g4(double v, int digits = 4) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

// Index of (point, run, axis, method, metric) -> (mean, stderr).
struct Lookup {
  std::map<std::tuple<std::int64_t, std::string, std::string, std::string, std::string>, std::pair<double, double>> m;
  std::map<std::string, std::string> unit;
  explicit Lookup(const Table& t) {
    const std::size_t P = t.column("point"), R = t.column("run"), A = t.column("axis"), M = t.column("method"),
                      K = t.column("metric"), U = t.column("unit"), V = t.column("mean"), S = t.column("stderr");
    for (std::size_t i = 0; i < t.rows(); ++i) {
      m[{t.integer(i, P), t.text(i, R), t.text(i, A), t.text(i, M), t.text(i, K)}] = {t.real(i, V), t.real(i, S)};
      unit[t.text(i, K)] = t.text(i, U);
    }
  }
  std::pair<double, double> get(std::int64_t p, const std::string& r, const std::string& a, const std::string& m_,
                                const std::string& k) const {
    const auto it = m.find({p, r, a, m_, k});
    return it == m.end() ? std::make_pair(std::nan(""), std::nan("")) : it->second;
  }
  bool has(const std::string& r, const std::string& a, const std::string& m_, const std::string& k) const {
    for (const auto& [key, v] : m)
      if (std::get<1>(key) == r && std::get<2>(key) == a && std::get<3>(key) == m_ && std::get<4>(key) == k &&
          std::isfinite(v.first))
        return true;
    return false;
  }
};

std::vector<std::string> run_axes_of(const SweepPlan& plan, const std::string& run) {
  const auto* r = plan.points.front().scenario.find_run(run);
  const auto a = experiments::run_axes(*r);
  std::vector<std::string> out;
  if (a.x) out.push_back("x");
  if (a.y) out.push_back("y");
  return out;
}

std::string file_safe(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) c = '_';
  return s;
}

struct Plot {
  std::string name, svg;
};

std::vector<Plot> make_plots(const SweepPlan& plan, const SweepResults& r) {
  const SweepSpec& spec = plan.spec;
  const Lookup L(r.results);
  std::vector<Plot> out;
  const bool line = spec.axes.size() == 1 || spec.mode == SweepMode::Zip;
  const bool heat = !line && spec.axes.size() == 2;
  for (const auto& run : spec.plot_runs)
    for (const auto& axis : run_axes_of(plan, run))
      for (const auto& metric : spec.metrics) {
        const std::string unit = L.unit.count(metric) ? L.unit.at(metric) : "";
        const std::string ylab = std::string(metric_title(metric)) + (unit.empty() ? "" : " (" + unit + ")");
        const std::string base = file_safe(run) + "_" + axis + "_" + metric;
        if (line) {
          const SweepAxis& a = spec.axes[0];
          experiments::PlotSpec p;
          p.title = spec.title + ": " + metric_title(metric) + ", " + run + " (" + axis + ")";
          p.x_label = a.label;
          p.y_label = ylab;
          p.x_log = a.log && a.is_numeric();
          if (!a.is_numeric())
            for (std::size_t i = 0; i < a.values.size(); ++i) p.x_categories.push_back(a.display(i));
          else {  // the whole axis, also where a point has no value (not measured)
            p.x_min = *std::min_element(a.numeric.begin(), a.numeric.end());
            p.x_max = *std::max_element(a.numeric.begin(), a.numeric.end());
          }
          for (const auto& m : kMethods) {
            if (!L.has(run, axis, m, metric)) continue;
            experiments::PlotSeries s;
            s.label = m == "none" ? "uncorrected" : m;
            s.style = experiments::PlotSeries::Style::Line;
            s.color = colour(m);
            for (const auto& pt : plan.points) {
              const auto [mean, se] = L.get(std::int64_t(pt.index), run, axis, m, metric);
              s.x.push_back(a.is_numeric() ? a.numeric[pt.value[0]] : double(pt.value[0]));
              s.y.push_back(mean);
              s.y_lo.push_back(std::isfinite(se) ? mean - se : std::nan(""));
              s.y_hi.push_back(std::isfinite(se) ? mean + se : std::nan(""));
            }
            p.series.push_back(std::move(s));
          }
          if (p.series.empty()) continue;
          // A method far off the uncorrected curve would flatten every other
          // line: the y range stops at 3x the largest uncorrected value.
          double ref = 0, top = 0;
          for (const auto& sr : p.series)
            for (double v : sr.y)
              if (std::isfinite(v)) (sr.label == "uncorrected" ? ref : top) = std::max(sr.label == "uncorrected" ? ref : top, v);
          if (ref > 0 && top > 3 * ref) {
            p.y_max = 3 * ref;
            p.y_min = 0.0;
            p.title += " (clipped at " + g4(3 * ref, 3) + ")";
          }
          out.push_back({base, experiments::render_svg(p)});
        } else if (heat) {
          const SweepAxis &ax = spec.axes[1], &ay = spec.axes[0];
          // A method's map shares its colour range with the uncorrected map, so
          // a difference shows as a difference of colour, not as full scale.
          auto range = [&](const std::string& m, double& lo, double& hi) {
            for (const auto& pt : plan.points) {
              const double v = L.get(std::int64_t(pt.index), run, axis, m, metric).first;
              if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
            }
          };
          for (const auto& m : kMethods) {
            if (!L.has(run, axis, m, metric)) continue;
            experiments::HeatmapSpec h;
            h.title = spec.title + ": " + metric_title(metric) + ", " + (m == "none" ? "uncorrected" : m) + ", " +
                      run + " (" + axis + ")";
            h.x_label = ax.label;
            h.y_label = ay.label;
            h.z_label = ylab;
            for (std::size_t i = 0; i < ax.values.size(); ++i) h.x_ticks.push_back(ax.display(i));
            for (std::size_t i = 0; i < ay.values.size(); ++i) h.y_ticks.push_back(ay.display(i));
            h.z.assign(ax.values.size() * ay.values.size(), std::nan(""));
            const bool vs_none = m != "none" && L.has(run, axis, "none", metric);
            double lo = std::numeric_limits<double>::infinity(), hi = -lo;
            range(m, lo, hi);
            if (vs_none) range("none", lo, hi);
            if (lo < hi) h.z_min = lo, h.z_max = hi;
            if (vs_none) h.faint.assign(h.z.size(), 0);
            for (const auto& pt : plan.points) {
              const std::size_t c = pt.value[0] * ax.values.size() + pt.value[1];
              const auto [mean, se] = L.get(std::int64_t(pt.index), run, axis, m, metric);
              h.z[c] = mean;
              if (vs_none) {
                // Not significant against the uncorrected value (the findings' rule).
                const auto [b, bse] = L.get(std::int64_t(pt.index), run, axis, "none", metric);
                h.faint[c] = std::isfinite(mean) && std::isfinite(b) &&
                             detail::significant_difference(mean, se, b, bse, b) == 0;
              }
            }
            if (vs_none)
              h.footnote = "hatched: within 2 s.e. (or 1%) of uncorrected; colours as the uncorrected map's";
            out.push_back({base + "_" + m, experiments::render_heatmap_svg(h)});
          }
        }
      }
  return out;
}

}  // namespace

std::string sweep_markdown(const SweepPlan& plan, const SweepResults& r) {
  const SweepSpec& spec = plan.spec;
  const Lookup L(r.results);
  std::ostringstream o;
  o << "# Sweep: " << spec.title << "\n\n";
  o << "Base scenario " << spec.base << "; " << plan.points.size() << " points x " << spec.replicates
    << " replicate" << (spec.replicates > 1 ? "s" : "") << " (" << (spec.mode == SweepMode::Grid ? "grid" : "zip")
    << ", seeds " << (spec.seeds == SeedPolicy::Common ? "common" : "independent") << "). Axes:";
  for (const auto& a : spec.axes) o << " " << a.key << " (" << a.values.size() << " values)";
  o << ".\n";
  {  // the base as the points see it before their axes
    const auto doc = scene::make_document(spec.base_text, spec.base_file, spec.overrides, spec.base_dir);
    const scene::SensorInfo sensor = scene::describe_sensor(doc.root, spec.base_file, spec.base_dir);
    o << "\nSensor, before each point's axis values: " << sensor.summary() << ".\n";
  }
  const bool se = spec.replicates > 1;
  for (const auto& run : spec.plot_runs)
    for (const auto& axis : run_axes_of(plan, run))
      for (const std::string metric : {"std_dx", "sigma_error"}) {
        std::vector<std::string> ms;
        for (const auto& m : kMethods)
          if (L.has(run, axis, m, metric)) ms.push_back(m);
        if (ms.empty()) continue;
        o << "\n## " << metric_title(metric) << " of " << run << " (" << axis << "), px"
          << (se ? ": mean +- standard error" : "") << "\n\n| point |";
        for (const auto& m : ms) o << " " << (m == "none" ? "uncorrected" : m) << " |";
        o << "\n|---|";
        for (std::size_t i = 0; i < ms.size(); ++i) o << "---:|";
        o << "\n";
        for (const auto& pt : plan.points) {
          o << "| " << pt.label << " |";
          for (const auto& m : ms) {
            const auto [mean, s] = L.get(std::int64_t(pt.index), run, axis, m, metric);
            o << " " << g4(mean) << (se && std::isfinite(s) ? " +- " + g4(s, 2) : "") << " |";
          }
          o << "\n";
        }
      }
  o << "\n## Findings\n\n";
  const std::size_t T = r.findings.column("text"), K = r.findings.column("kind");
  std::size_t shown = 0;
  for (std::size_t i = 0; i < r.findings.rows(); ++i) {
    if (r.findings.text(i, K) == "best") continue;
    if (shown++ < 40) o << "- " << r.findings.text(i, T) << "\n";
  }
  for (std::size_t i = 0; i < r.findings.rows(); ++i)
    if (r.findings.text(i, K) == "best" && shown++ < 60) o << "- " << r.findings.text(i, T) << "\n";
  if (shown == 0) o << "- none: no method changes its verdict along the axis\n";
  if (shown > 60) o << "- ... " << (shown - 60) << " more in findings.csv\n";
  if (!r.notes.empty()) {
    o << "\n## Notes\n\n";
    for (std::size_t i = 0; i < r.notes.size() && i < 10; ++i) o << "- " << r.notes[i] << "\n";
    if (r.notes.size() > 10) o << "- ... " << (r.notes.size() - 10) << " more in notes.txt\n";
  }
  o << "\nTables: results.csv (point x run x axis x method x metric), raw.csv (every replicate), points.csv, "
       "findings.csv; plots in plots/.\n";
  return o.str();
}

void write_sweep_files(const SweepPlan& plan, const SweepResults& r, io::OutputDir& out) {
  const std::string md = sweep_markdown(plan, r);
  io::write_text_atomic(out.path("summary.md"), md);
  for (const Table* t : {&r.points, &r.raw, &r.results, &r.findings})
    out.write_table(t->name() + ".csv", *t);
  nlohmann::json j{{"points", r.points.to_json()},
                   {"results", r.results.to_json()},
                   {"findings", r.findings.to_json()},
                   {"notes", r.notes}};
  io::write_text_atomic(out.path("results.json"), j.dump(1) + "\n");
  std::string notes;
  for (const auto& n : r.notes) notes += n + "\n";
  io::write_text_atomic(out.path("notes.txt"), notes);
  io::write_text_atomic(out.path("sweep.toml"), plan.spec.text);
  // The base as the points saw it: with the --set overrides, before the axes.
  io::write_text_atomic(out.path("base.toml"),
                        scene::make_document(plan.spec.base_text, plan.spec.base_file, plan.spec.overrides, plan.spec.base_dir).text);
  for (const auto& p : make_plots(plan, r)) {
    io::write_text_atomic(out.path("plots/" + p.name + ".svg"), p.svg);
    const auto png = io::svg_to_png(p.svg);
    io::write_bytes_atomic(out.path("plots/" + p.name + ".png"), png);
  }
}

}  // namespace starsim::study
