// Files of the field grid (fieldgrid.h): tables, FITS maps, heat maps, report.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "fieldgrid_detail.h"
#include "starsim/experiments/svg_plot.h"
#include "starsim/io/fits.h"
#include "starsim/io/svg_raster.h"
#include "starsim/io/table.h"

namespace starsim::study {

namespace {

using analysis::Axis;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fixed(double v, int d = 4) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(d) << v;
  return o.str();
}

std::string pct(double f) {
  if (!std::isfinite(f)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << 100.0 * f << "%";
  return o.str();
}

std::string deg_label(double v) {
  std::ostringstream o;
  o << std::defaultfloat << std::setprecision(4) << (std::abs(v) < 1e-12 ? 0.0 : v);
  return o.str();
}

std::string metric_label(GridMetric m) {
  return m == GridMetric::Rms ? "RMS position error" : m == GridMetric::Sigma ? "position error sigma" : "std(DX)";
}

io::Table cells_table(const FieldGridResults& r) {
  io::Table t("cells", {{"ix", "", io::ColumnType::Integer},
                        {"iy", "", io::ColumnType::Integer},
                        {"field_x_deg", "deg", io::ColumnType::Real},
                        {"field_y_deg", "deg", io::ColumnType::Real},
                        {"axis", "", io::ColumnType::Text},
                        {"policy", "", io::ColumnType::Text},
                        {"method", "", io::ColumnType::Text},
                        {"metric", "", io::ColumnType::Text},
                        {"before", "px", io::ColumnType::Real},
                        {"after", "px", io::ColumnType::Real},
                        {"improvement", "", io::ColumnType::Real},
                        {"change", "px", io::ColumnType::Real},
                        {"change_se", "px", io::ColumnType::Real},
                        {"significant", "", io::ColumnType::Integer}});
  const auto& s = r.scenario;
  for (const auto& c : r.cells)
    for (GridMetric m : {GridMetric::StdDx, GridMetric::Rms, GridMetric::Sigma})
      if (const MetricCell* mc = c.metric(m))
        t.add_row({std::int64_t(c.ix), std::int64_t(c.iy), s.x_deg(c.ix), s.y_deg(c.iy),
                   std::string(analysis::axis_name(c.axis)), c.policy, c.method, std::string(metric_name(m)),
                   mc->before, mc->after, mc->improvement, mc->change, mc->change_se,
                   std::int64_t(mc->significant)});
  return t;
}

io::Table summary_table(const FieldGridResults& r) {
  io::Table t("summary", {{"policy", "", io::ColumnType::Text},
                          {"method", "", io::ColumnType::Text},
                          {"axis", "", io::ColumnType::Text},
                          {"metric", "", io::ColumnType::Text},
                          {"mean_before", "px", io::ColumnType::Real},
                          {"mean_after", "px", io::ColumnType::Real},
                          {"mean_improvement", "", io::ColumnType::Real},
                          {"helps", "", io::ColumnType::Real},
                          {"hurts", "", io::ColumnType::Real},
                          {"worst_field_x_deg", "deg", io::ColumnType::Real},
                          {"worst_field_y_deg", "deg", io::ColumnType::Real},
                          {"worst_ratio", "", io::ColumnType::Real}});
  const auto& s = r.scenario;
  for (const auto& p : r.summary)
    t.add_row({p.policy, p.method, std::string(analysis::axis_name(p.axis)), std::string(metric_name(p.metric)),
               p.mean_before, p.mean_after, p.mean_improvement, p.helps, p.hurts, s.x_deg(p.worst_ix),
               s.y_deg(p.worst_iy), p.worst_ratio});
  return t;
}

// One map: a value per cell (row iy, column ix) from the cells of (policy, method, axis).
std::vector<const CellResult*> map_cells(const FieldGridResults& r, const std::string& policy, const std::string& method,
                                         Axis a) {
  const auto& p = r.scenario.grid;
  std::vector<const CellResult*> out(std::size_t(p.nx * p.ny), nullptr);
  for (const auto& c : r.cells)
    if (c.policy == policy && c.method == method && c.axis == a) out[std::size_t(c.iy * p.nx + c.ix)] = &c;
  return out;
}

void write_map_fits(const FieldGridResults& r, const std::vector<const CellResult*>& cells, GridMetric m,
                    const std::string& policy, const std::string& method, Axis a, const std::filesystem::path& path) {
  const auto& s = r.scenario;
  const auto& p = s.grid;
  std::vector<ImageF> planes(4, ImageF(p.nx, p.ny, 0.0f));
  for (int iy = 0; iy < p.ny; ++iy)
    for (int ix = 0; ix < p.nx; ++ix) {
      const MetricCell& mc = *cells[std::size_t(iy * p.nx + ix)]->metric(m);
      planes[0](ix, iy) = float(mc.before);
      planes[1](ix, iy) = float(mc.after);
      planes[2](ix, iy) = float(mc.improvement);
      planes[3](ix, iy) = mc.significant < 0 ? std::numeric_limits<float>::quiet_NaN() : float(mc.significant);
    }
  io::FrameMeta meta;
  meta.bunit = "";
  meta.scenario = s.ms.base.text;
  const double dx = p.width_deg / p.nx, dy = p.height_deg / p.ny;
  meta.keywords = {
      {"CTYPE1", 0, "FIELD-X", "field angle x (camera frame)"},
      {"CUNIT1", 0, "deg", ""},
      {"CRPIX1", 1.0, "", "pixel 1 is the first cell"},
      {"CRVAL1", s.x_deg(0), "", "[deg] field x of the first cell's centre"},
      {"CDELT1", dx, "", "[deg] cell width"},
      {"CTYPE2", 0, "FIELD-Y", "field angle y (camera frame)"},
      {"CUNIT2", 0, "deg", ""},
      {"CRPIX2", 1.0, "", "pixel 1 is the first cell"},
      {"CRVAL2", s.y_deg(0), "", "[deg] field y of the first cell's centre"},
      {"CDELT2", dy, "", "[deg] cell height"},
      {"PLANE1", 0, "before", "[px] uncorrected, mean over replicates"},
      {"PLANE2", 0, "after", "[px] corrected, mean over replicates"},
      {"PLANE3", 0, "improvement", "1 - after / before"},
      {"PLANE4", 0, "significant", "1: change > 2 SE, 0: within, NaN: unknown"},
      {"POLICY", 0, policy, "compensation policy"},
      {"METHOD", 0, method, "compensation method"},
      {"METRIC", 0, metric_name(m), "figure of merit"},
      {"AXIS", 0, analysis::axis_name(a), "axis of the centroid"},
      {"NREPL", double(p.replicates), "", "Monte Carlo replicates"},
  };
  io::write_fits_planes(path, planes, meta);
}

enum class MapKind { Before, After, Improvement };

// before / after maps share one colour range per metric and axis: 0 .. the largest "before" of the grid.
std::string heatmap_svg(const FieldGridResults& r, const std::vector<const CellResult*>& cells, GridMetric m,
                        const std::string& policy, const std::string& method, Axis a, MapKind kind, double z_top) {
  const bool before = kind == MapKind::Before;
  const auto& s = r.scenario;
  const auto& p = s.grid;
  experiments::HeatmapSpec h;
  const std::string an = analysis::axis_name(a);
  h.x_label = "field x (deg)";
  h.y_label = "field y (deg)";
  for (int ix = 0; ix < p.nx; ++ix) h.x_ticks.push_back(deg_label(s.x_deg(ix)));
  for (int iy = 0; iy < p.ny; ++iy) h.y_ticks.push_back(deg_label(s.y_deg(iy)));
  h.width_px = std::max(640, 60 * p.nx + 182);
  h.height_px = std::max(440, 40 * p.ny + 120);
  bool any_faint = false;
  for (int iy = 0; iy < p.ny; ++iy)
    for (int ix = 0; ix < p.nx; ++ix) {
      const MetricCell& mc = *cells[std::size_t(iy * p.nx + ix)]->metric(m);
      h.z.push_back(kind == MapKind::Before  ? mc.before
                    : kind == MapKind::After ? mc.after
                                             : 100.0 * mc.improvement);
      if (kind == MapKind::Improvement) {
        h.faint.push_back(mc.significant == 0);
        any_faint = any_faint || mc.significant == 0;
        const bool helps = mc.significant == 1 ? mc.change > 0 : (mc.significant == 0 ? false : mc.after / mc.before < 0.98);
        h.region.push_back(helps ? 1 : 0);
      }
    }
  if (kind != MapKind::Improvement) {
    h.title = metric_label(m) + " along " + an + (before ? ", uncorrected" : ", after " + policy + " " + method);
    h.z_label = metric_label(m) + " (px)";
    h.z_min = 0.0;
    h.z_max = z_top;
    h.footnote = "colours from 0 to the largest uncorrected value (shared by the before and after maps)";
  } else {
    h.title = metric_label(m) + " along " + an + ": improvement, " + policy + " " + method;
    h.z_label = "improvement (%), colours clipped to +-100";
    h.z_min = -100.0;
    h.z_max = 100.0;
    h.footnote = std::string("red line: edge of the cells it helps") +
                 (any_faint ? "; (hatched): within 2 SE of no change" : "") + "; " + std::to_string(p.replicates) +
                 " replicates";
  }
  return experiments::render_heatmap_svg(h);
}

}  // namespace

std::string fieldgrid_markdown(const FieldGridResults& r) {
  const auto& s = r.scenario;
  const auto& p = s.grid;
  const GridMetric M = detail::headline_metric(s);
  std::ostringstream o;
  o << "# Field grid: " << s.ms.base.file << "\n\n";
  o << p.nx << " x " << p.ny << " field points over " << deg_label(p.width_deg) << " x " << deg_label(p.height_deg)
    << " deg (cells of " << deg_label(p.width_deg / p.nx) << " x " << deg_label(p.height_deg / p.ny)
    << " deg), a run along x and one along y at each, " << p.replicates << " replicates; calibration grid "
    << p.calibration_nx << " x " << p.calibration_ny << ", field polynomial of degree " << p.field_degree
    << ". Headline: " << metric_label(M) << " with " << p.method << ".\n\n";
  o << "Sensor: " << s.ms.base.sensor.summary() << ".\n\n";
  o << "## Findings\n\n";
  for (const auto& f : r.findings) o << "- " << f.text << "\n";
  o << "\n## Over the field (mean over cells)\n\n";
  o << "| policy | method | axis | metric | before (px) | after (px) | improvement | helps | hurts | worst cell (deg) | "
       "worst after/before |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& ps : r.summary) {
    if (ps.policy == "none") continue;
    o << "| " << ps.policy << " | " << ps.method << " | " << analysis::axis_name(ps.axis) << " | "
      << metric_name(ps.metric) << " | " << fixed(ps.mean_before) << " | " << fixed(ps.mean_after) << " | "
      << pct(ps.mean_improvement) << " | " << pct(ps.helps) << " | " << pct(ps.hurts) << " | ("
      << deg_label(s.x_deg(ps.worst_ix)) << ", " << deg_label(s.y_deg(ps.worst_iy)) << ") | " << fixed(ps.worst_ratio, 3)
      << " |\n";
  }
  o << "\nhelps / hurts: fraction of the cells whose change exceeds 2 standard errors over the replicates"
    << (p.replicates < 2 ? " (one replicate: a 2% dead band instead)" : "") << ". Every cell: cells.csv; maps: maps/*.fits; "
    << "heat maps: plots/.\n";
  return o.str();
}

std::string write_fieldgrid_files(const FieldGridResults& r, io::OutputDir& out) {
  const auto& s = r.scenario;
  const GridMetric M = detail::headline_metric(s);
  out.write_table("cells.csv", cells_table(r));
  out.write_table("summary.csv", summary_table(r));
  io::Table f("findings", {{"kind", "", io::ColumnType::Text}, {"axis", "", io::ColumnType::Text},
                           {"text", "", io::ColumnType::Text}});
  for (const auto& x : r.findings) f.add_row({x.kind, x.axis, x.text});
  out.write_table("findings.csv", f);
  io::write_text_atomic(out.path("scenario.toml"), s.ms.base.text);
  // Maps of every policy, method, metric and axis; heat maps of the headline metric.
  for (Axis a : {Axis::X, Axis::Y}) {
    const std::string an = analysis::axis_name(a);
    for (const auto& [policy, method] : detail::policy_combos(s)) {
      const auto cells = map_cells(r, policy, method, a);
      for (GridMetric m : {GridMetric::StdDx, GridMetric::Rms, GridMetric::Sigma}) {
        if (!cells.front()->metric(m)) continue;
        const std::string name = policy == "none" ? std::string("none_") + metric_name(m) + "_" + an
                                                  : policy + "_" + method + "_" + metric_name(m) + "_" + an;
        write_map_fits(r, cells, m, policy, method, a, out.path("maps/" + name + ".fits"));
        // PNG heat maps: the uncorrected map of every metric; for the headline method after and
        // improvement in every metric; for the other methods the improvement in the headline metric.
        double top = 0;
        for (const CellResult* c : cells) top = std::max(top, c->metric(m)->before);
        auto plot = [&, &policy = policy, &method = method](const std::string& file, MapKind kind) {  // clang 14
          const std::string svg = heatmap_svg(r, cells, m, policy, method, a, kind, top);
          io::write_text_atomic(out.path("plots/" + file + ".svg"), svg);
          io::write_bytes_atomic(out.path("plots/" + file + ".png"), io::svg_to_png(svg));
        };
        if (policy == "none") {
          plot(std::string("before_") + metric_name(m) + "_" + an, MapKind::Before);
        } else if (method == s.grid.method) {
          plot(name, MapKind::Improvement);
          plot(name + "_after", MapKind::After);
        } else if (m == M) {
          plot(name, MapKind::Improvement);
        }
      }
    }
  }
  const std::string md = fieldgrid_markdown(r);
  io::write_text_atomic(out.path("report.md"), md);
  return md;
}

std::string run_fieldgrid(const FieldGridScenario& s, const std::string& out_dir, const FieldGridOptions& options) {
  io::OutputDir out(out_dir, {options.force, "fieldgrid"});
  const FieldGridResults r = compute_fieldgrid(s, options.monitor);
  write_fieldgrid_files(r, out);
  out.commit();
  std::ostringstream o;
  o << "field grid " << s.grid.nx << " x " << s.grid.ny << ", " << s.grid.replicates << " replicates -> " << out_dir
    << "\n";
  for (const auto& f : r.findings)
    if (f.kind == "contour" || f.kind == "recovery") o << "- " << f.text << "\n";
  o << "The full report is report.md; heat maps in plots/, FITS maps in maps/, every cell in cells.csv.\n";
  return o.str();
}

}  // namespace starsim::study
