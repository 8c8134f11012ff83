// The calibration's result folder (calibrate.h): tables, report, plots and
// the calibrated scenario.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <limits>
#include <sstream>

#include "calibrate_detail.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/output_dir.h"
#include "starsim/io/svg_raster.h"
#include "starsim/io/table.h"

namespace starsim::calibrate {

namespace {

using io::Column;
using io::ColumnType;
using io::Table;

std::string num(double v, int digits = 4) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return "inf";
  char b[48];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

// A name as a file-name part.
std::string file_part(const std::string& s) {
  std::string o;
  for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return o;
}

struct TermRow {
  std::string target, bin;
  double value, sigma, model, model_se, residual;
  bool excluded;  // a curve bin the measurement gives no sigma: outside chi^2
};

std::vector<TermRow> term_rows(const CalibrationSpec& spec, const Evaluation& e) {
  std::vector<TermRow> rows;
  std::size_t k = 0;
  for (const auto& g : spec.targets) {
    if (!g.curve) {
      rows.push_back({g.name, "", g.value, g.sigma, e.model[k], e.model_se[k], e.residual[k], false});
      ++k;
      continue;
    }
    for (int b = 0; b < g.bins; ++b, ++k) {
      char bin[32];
      std::snprintf(bin, sizeof bin, "%.3f-%.3f", double(b) / g.bins, double(b + 1) / g.bins);
      const bool excluded = !std::isfinite(g.curve_sigma[b]);
      rows.push_back({g.name, bin, g.curve_value[b], g.curve_sigma[b], e.model[k], e.model_se[k],
                      excluded ? std::numeric_limits<double>::quiet_NaN() : e.residual[k], excluded});
    }
  }
  return rows;
}

// The result tables of a calibration (the CSV files).
struct ResultTables {
  Table params, profiles, targets, progress, directions;
};

ResultTables result_tables(const CalibrationSpec& spec, const CalibrationResult& res, const std::vector<TermRow>& rows) {
  const std::size_t P = spec.parameters.size();
  Table params("parameters", {{"parameter", "", ColumnType::Text},
                              {"key", "", ColumnType::Text},
                              {"min", "", ColumnType::Real},
                              {"max", "", ColumnType::Real},
                              {"start", "", ColumnType::Real},
                              {"best", "", ColumnType::Real},
                              {"sigma", "", ColumnType::Real},
                              {"sigma_fraction_of_range", "", ColumnType::Real},
                              {"status", "", ColumnType::Text},
                              {"slice_lo", "", ColumnType::Real},
                              {"slice_hi", "", ColumnType::Real}});
  for (std::size_t p = 0; p < P; ++p) {
    const auto& q = spec.parameters[p];
    const auto& r = res.parameters[p];
    const bool sl = !r.profile.empty();
    params.add_row({q.label, q.key, q.min, q.max, q.start, r.best, r.sigma, r.sigma / (q.max - q.min), r.status,
                    sl ? r.profile_lo : std::numeric_limits<double>::quiet_NaN(),
                    sl ? r.profile_hi : std::numeric_limits<double>::quiet_NaN()});
  }
  Table profiles("profiles", {{"parameter", "", ColumnType::Text},
                              {"value", "", ColumnType::Real},
                              {"objective", "", ColumnType::Real}});
  for (std::size_t p = 0; p < P; ++p)
    for (const auto& [v, f] : res.parameters[p].profile) profiles.add_row({spec.parameters[p].label, v, f});
  Table targets("targets", {{"target", "", ColumnType::Text},
                            {"bin", "", ColumnType::Text},
                            {"measured", "", ColumnType::Real},
                            {"sigma", "", ColumnType::Real},
                            {"model", "", ColumnType::Real},
                            {"model_se", "", ColumnType::Real},
                            {"difference_pct", "%", ColumnType::Real},
                            {"residual", "", ColumnType::Real},
                            {"excluded", "", ColumnType::Integer}});
  for (const auto& r : rows)
    targets.add_row({r.target, r.bin, r.value, r.sigma, r.model, r.model_se,
                     r.bin.empty() && r.value != 0 ? 100.0 * (r.model - r.value) / r.value
                                                   : std::numeric_limits<double>::quiet_NaN(),
                     r.residual, std::int64_t(r.excluded)});
  std::vector<Column> pc{{"evaluation", "", ColumnType::Integer}, {"phase", "", ColumnType::Text}};
  for (const auto& q : spec.parameters) pc.push_back({q.label, "", ColumnType::Real});
  pc.push_back({"objective", "", ColumnType::Real});
  pc.push_back({"best", "", ColumnType::Real});
  Table progress("progress", pc);
  for (const auto& r : res.progress) {
    std::vector<io::Cell> row{std::int64_t(r.evaluation), r.phase};
    for (double t : r.theta) row.push_back(t);
    row.push_back(r.objective);
    row.push_back(r.best);
    progress.add_row(std::move(row));
  }
  std::vector<Column> dc{{"direction", "", ColumnType::Integer}, {"singular_value", "", ColumnType::Real},
                         {"chi2_change_over_range", "", ColumnType::Real}};
  for (const auto& q : spec.parameters) dc.push_back({q.label, "", ColumnType::Real});
  Table directions("directions", dc);
  for (std::size_t k = 0; k < res.singular_values.size(); ++k) {
    std::vector<io::Cell> row{std::int64_t(k + 1), res.singular_values[k],
                              res.singular_values[k] * res.singular_values[k]};
    for (double v : res.singular_vectors[k]) row.push_back(v);
    directions.add_row(std::move(row));
  }

  return {std::move(params), std::move(profiles), std::move(targets), std::move(progress), std::move(directions)};
}

// calibrated.toml: the base with the best values, its provenance first.
std::string calibrated_toml(const CalibrationSpec& spec, const CalibrationResult& res, const std::vector<TermRow>& rows) {
  const Evaluation& best = res.best;
  const std::size_t P = spec.parameters.size();
  std::ostringstream cal;
  cal << "# Calibrated by `starsim calibrate " << spec.file << "` (" << spec.title << ") from " << spec.base_file
      << ",\n# objective chi^2 = " << num(best.objective, 6) << " over "
      << std::count_if(rows.begin(), rows.end(), [](const TermRow& r) { return !r.excluded; }) << " terms, "
      << res.evaluations << " evaluations, " << spec.replicates << " replicates. Fitted:\n";
  for (std::size_t p = 0; p < P; ++p)
    cal << "#   " << spec.parameters[p].key << " = " << detail::literal(best.theta[p]) << "  (+- "
        << num(res.parameters[p].sigma, 2) << ", " << res.parameters[p].status << ")\n";
  cal << "\n" << scenario_text_at(spec, best.theta);

  return cal.str();
}

// report.md.
std::string report_markdown(const CalibrationSpec& spec, const CalibrationResult& res, const std::vector<TermRow>& rows) {
  const Evaluation& best = res.best;
  const std::size_t P = spec.parameters.size();
  std::ostringstream md;
  md << "# Calibration: " << spec.title << "\n\n";
  md << "Base `" << spec.base_file << "`, " << P << " parameters, " << spec.targets.size() << " targets ("
     << rows.size() << " terms), " << spec.replicates << " replicates with common random numbers; optimiser "
     << spec.optimizer.global << " (" << spec.optimizer.global_evaluations << ") then " << spec.optimizer.local
     << " (at most " << spec.optimizer.local_evaluations << "); " << res.evaluations << " evaluations in all.\n\n";
  if (!best.failure.empty()) md << "**The best point could not be measured:** " << best.failure << "\n\n";
  md << "Objective chi^2 = " << num(best.objective, 5) << "\n\n";
  md << "| parameter | min | max | start | best | 1-sigma (curvature) | status | slice: chi^2 - best <= 1 |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t p = 0; p < P; ++p) {
    const auto& q = spec.parameters[p];
    const auto& r = res.parameters[p];
    const std::string slice = r.profile.empty() ? "-" : num(r.profile_lo, 4) + " .. " + num(r.profile_hi, 4);
    md << "| " << q.label << " | " << num(q.min) << " | " << num(q.max) << " | " << num(q.start) << " | "
       << num(r.best, 5) << " | " << num(r.sigma, 2) << " | " << r.status << " | " << slice << " |\n";
  }
  md << "\n1-sigma: Gauss-Newton, from the residuals' Jacobian at the best point (the targets' uncertainties "
        "taken at face value, not rescaled by the fit's chi^2). determined: 1-sigma below 10% of the range; "
        "weak: 10-50%; degenerate: more than half of the range (the targets do not pin it down); at bound: "
        "the best value sits on a bound. The slice (chi^2 with this parameter moved across its range, the others "
        "held at the best point; plots/profiles.svg) is the non-linear check: where the figures depend on a "
        "parameter only in quadrature (a noise floor), the curvature at a best point near zero says nothing and "
        "the slice tells.\n\n";
  // A slice point below the best: the local phase stopped short of the minimum.
  for (std::size_t p = 0; p < P; ++p)
    for (const auto& [v, f] : res.parameters[p].profile)
      if (f < best.objective - 1e-9 * std::max(1.0, best.objective)) {
        md << "**Note:** the slice of " << spec.parameters[p].label << " reaches chi^2 = " << num(f, 5) << " at "
           << num(v, 5) << ", below the best point's: the local phase stopped short of the minimum there (more "
           << "optimizer.local_evaluations, or a tighter xtol_rel, would move it).\n\n";
        break;
      }
  double rms = 0;
  int nfig = 0;
  md << "| target | measured | model | +- (replicates) | difference | residual (sigma) |\n|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    if (!r.bin.empty()) continue;
    const double d = 100.0 * (r.model - r.value) / r.value;
    rms += d * d;
    ++nfig;
    md << "| " << r.target << " | " << num(r.value, 4) << " | " << num(r.model, 4) << " | " << num(r.model_se, 2)
       << " | " << num(d, 3) << "% | " << num(r.residual, 3) << " |\n";
  }
  if (nfig) md << "\nRMS of the figures' relative differences: " << num(std::sqrt(rms / nfig), 3) << "%\n";
  for (const auto& g : spec.targets) {
    if (!g.curve) continue;
    double c2 = 0;
    int n = 0;
    for (const auto& r : rows)
      if (r.target == g.name && !r.bin.empty() && !r.excluded) c2 += r.residual * r.residual, ++n;
    md << "\nCurve target '" << g.name << "' (run " << g.run << ", " << g.bins << " bins of U" << (g.axis == "x" ? "X" : "Y")
       << "): chi^2 " << num(c2, 4) << " over " << n << " bins (plots/curve_" << file_part(g.name) << ".svg).\n";
  }
  md << "\n## Directions in parameter space\n\nSingular values s of the Jacobian of the residuals in normalised "
        "coordinates (each parameter's range = 1): moving the whole range along a direction changes chi^2 by "
        "s^2. s < 1: the targets do not determine that combination.\n\n| s | s^2 |";
  for (const auto& q : spec.parameters) md << " " << q.label << " |";
  md << "\n|---|---|";
  for (std::size_t p = 0; p < P; ++p) md << "---|";
  md << "\n";
  for (std::size_t k = 0; k < res.singular_values.size(); ++k) {
    const double s = res.singular_values[k];
    md << "| " << num(s, 3) << " | " << num(s * s, 3) << (s < 1 ? " (degenerate)" : "") << " |";
    for (double v : res.singular_vectors[k]) md << " " << num(v, 2) << " |";
    md << "\n";
  }
  if (P > 1 && !res.singular_values.empty()) {
    md << "\nCorrelations:\n\n| |";
    for (const auto& q : spec.parameters) md << " " << q.label << " |";
    md << "\n|---|";
    for (std::size_t p = 0; p < P; ++p) md << "---|";
    md << "\n";
    for (std::size_t p = 0; p < P; ++p) {
      md << "| " << spec.parameters[p].label << " |";
      for (std::size_t r = 0; r < P; ++r) md << " " << num(res.correlation[p][r], 2) << " |";
      md << "\n";
    }
  }
  md << "\nFiles: parameters.csv, targets.csv, progress.csv (every evaluation), directions.csv, calibrate.json, "
        "profiles.csv, calibrated.toml (the base with the best values, ready for `starsim microstep`), "
        "calibration.toml, plots/progress.svg, plots/profiles.svg.\n";

  return md.str();
}

// plots/progress.svg: the objective per evaluation and the best so far.
std::string progress_svg(const CalibrationSpec& spec, const CalibrationResult& res) {
  experiments::PlotSpec pp;
  pp.title = "Calibration progress: " + spec.title;
  pp.x_label = "evaluation";
  pp.y_label = "log10 chi^2";
  {
    experiments::PlotSeries g, bestline, loc, cur;
    g.label = "global phase";
    bestline.label = "best so far";
    loc.label = "local phase";
    cur.label = "curvature and slices";
    g.color = "#1f77b4";
    loc.color = "#2ca02c";
    cur.color = "#999999";
    bestline.style = experiments::PlotSeries::Style::Line;
    bestline.color = "#d62728";
    // Points where a figure could not be measured (the objective's 1e12
    // penalty) would flatten the plot: counted in the title instead.
    int failed = 0;
    for (const auto& r : res.progress) {
      if (r.objective >= 1e11) {
        ++failed;
        continue;
      }
      auto& s = r.phase == "global" ? g : r.phase == "local" ? loc : cur;
      s.x.push_back(r.evaluation);
      s.y.push_back(std::log10(std::max(r.objective, 1e-12)));
      bestline.x.push_back(r.evaluation);
      bestline.y.push_back(std::log10(std::max(r.best, 1e-12)));
    }
    for (auto* s : {&g, &loc, &cur})
      if (!s->x.empty()) pp.series.push_back(*s);
    pp.series.push_back(bestline);
    if (failed)
      pp.title += " (" + std::to_string(failed) + " evaluation" + (failed > 1 ? "s" : "") +
                  " with unmeasurable figures not shown)";
  }
  return experiments::render_svg(pp);
}

// plots/profiles.svg: the slices through the best point.
std::string profiles_svg(const CalibrationSpec& spec, const CalibrationResult& res) {
  const Evaluation& best = res.best;
  const std::size_t P = spec.parameters.size();
  experiments::PlotSpec ps;
  ps.title = "Slices through the best point: " + spec.title;
  ps.x_label = "parameter value, as a fraction of its range";
  ps.y_label = "chi^2 - best";
  ps.y_min = 0;
  ps.y_max = 50;
  {
    static const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
    for (std::size_t p = 0; p < P; ++p) {
      const auto& q = spec.parameters[p];
      experiments::PlotSeries sl;
      sl.label = q.label;
      sl.style = experiments::PlotSeries::Style::Line;
      sl.color = colours[p % 10];
      for (const auto& [v, f] : res.parameters[p].profile) {
        sl.x.push_back((v - q.min) / (q.max - q.min));
        sl.y.push_back(std::min(f - best.objective, 50.0));
      }
      if (!sl.x.empty()) ps.series.push_back(sl);
    }
  }

  return experiments::render_svg(ps);
}

// calibrate.json.
nlohmann::json calibrate_json(const CalibrationSpec& spec, const CalibrationResult& res, const std::vector<TermRow>& rows) {
  const Evaluation& best = res.best;
  const std::size_t P = spec.parameters.size();
  nlohmann::json j;
  j["title"] = spec.title;
  j["base"] = spec.base_file;
  j["replicates"] = spec.replicates;
  j["evaluations"] = res.evaluations;
  j["objective"] = best.objective;
  j["failure"] = best.failure;
  for (std::size_t p = 0; p < P; ++p) {
    const auto& q = spec.parameters[p];
    const auto& r = res.parameters[p];
    j["parameters"].push_back({{"key", q.key}, {"label", q.label}, {"min", q.min}, {"max", q.max},
                               {"best", r.best}, {"sigma", std::isfinite(r.sigma) ? nlohmann::json(r.sigma) : nlohmann::json()},
                               {"status", r.status}});
  }
  for (const auto& r : rows)
    j["terms"].push_back({{"target", r.target}, {"bin", r.bin},
                          {"measured", std::isfinite(r.value) ? nlohmann::json(r.value) : nlohmann::json()},
                          {"model", std::isfinite(r.model) ? nlohmann::json(r.model) : nlohmann::json()},
                          {"residual", std::isfinite(r.residual) ? nlohmann::json(r.residual) : nlohmann::json()},
                          {"excluded", r.excluded}});
  j["singular_values"] = res.singular_values;
  return j;
}

// plots/curve_NAME.svg + .png: each curve target's measured bins and the model at the best point.
void write_curve_plots(const CalibrationSpec& spec, const Evaluation& best, io::OutputDir& out) {
  std::size_t k = 0;
  for (const auto& g : spec.targets) {
    if (!g.curve) {
      ++k;
      continue;
    }
    experiments::PlotSpec c;
    c.title = "Curve target '" + g.name + "': mean D" + std::string(g.axis == "x" ? "X" : "Y") + " per bin";
    c.x_label = g.axis == "x" ? "UX (px)" : "UY (px)";
    c.y_label = g.axis == "x" ? "DX (px)" : "DY (px)";
    experiments::PlotSeries meas, excluded, model;
    meas.label = "measured (+- 1 sigma)";
    excluded.label = "measured, no sigma: excluded from chi^2";
    excluded.color = "#7f7f7f";
    model.label = "model at the best point";
    model.style = experiments::PlotSeries::Style::Line;
    model.color = "#d62728";
    for (int b = 0; b < g.bins; ++b, ++k) {
      const double u = (b + 0.5) / g.bins;
      if (!std::isfinite(g.curve_sigma[b])) {
        if (std::isfinite(g.curve_value[b])) excluded.x.push_back(u), excluded.y.push_back(g.curve_value[b]);
      } else {
        meas.x.push_back(u);
        meas.y.push_back(g.curve_value[b]);
        meas.y_lo.push_back(g.curve_value[b] - g.curve_sigma[b]);
        meas.y_hi.push_back(g.curve_value[b] + g.curve_sigma[b]);
      }
      model.x.push_back(u);
      model.y.push_back(best.model[k]);
    }
    c.series = {meas, model};
    if (!excluded.x.empty()) c.series.push_back(excluded);
    c.x_min = 0;
    c.x_max = 1;
    const std::string svg = experiments::render_svg(c);
    io::write_text_atomic(out.path("plots/curve_" + file_part(g.name) + ".svg"), svg);
    io::write_bytes_atomic(out.path("plots/curve_" + file_part(g.name) + ".png"), io::svg_to_png(svg));
  }
}

}  // namespace

std::string run_calibrate(const CalibrationSpec& spec, const std::string& out_dir, const CalibrateOptions& options) {
  io::OutputDir out(out_dir, {options.force, "calibrate"});
  const CalibrationResult res = run_calibration(spec, options.monitor);
  const std::vector<TermRow> rows = term_rows(spec, res.best);
  const auto [params, profiles, targets, progress, directions] = result_tables(spec, res, rows);
  const std::string report = report_markdown(spec, res, rows);
  const std::string progress_plot = progress_svg(spec, res), profiles_plot = profiles_svg(spec, res);
  const nlohmann::json j = calibrate_json(spec, res, rows);
  out.write_table("parameters.csv", params);
  out.write_table("targets.csv", targets);
  out.write_table("progress.csv", progress);
  out.write_table("directions.csv", directions);
  io::write_text_atomic(out.path("calibrate.json"), j.dump(2) + "\n");
  io::write_text_atomic(out.path("calibrated.toml"), calibrated_toml(spec, res, rows));
  io::write_text_atomic(out.path("calibration.toml"), spec.text);
  io::write_text_atomic(out.path("report.md"), report);
  io::write_text_atomic(out.path("plots/progress.svg"), progress_plot);
  io::write_bytes_atomic(out.path("plots/progress.png"), io::svg_to_png(progress_plot));
  if (profiles.rows() > 0) {
    out.write_table("profiles.csv", profiles);
    io::write_text_atomic(out.path("plots/profiles.svg"), profiles_plot);
    io::write_bytes_atomic(out.path("plots/profiles.png"), io::svg_to_png(profiles_plot));
  }
  write_curve_plots(spec, res.best, out);
  out.commit();
  return report;
}

}  // namespace starsim::calibrate
