// The field-grid study (fieldgrid.h): scenario, plan, runs, policies, cells.
#include "starsim/analysis/compensation_methods.h"
#include "starsim/core/parallel.h"
#include "starsim/study/fieldgrid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "starsim/analysis/compensation_field.h"
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "starsim/core/experiment.h"
#include "starsim/core/rng.h"
#include "starsim/scene/param_table.h"
#include "fieldgrid_detail.h"

namespace starsim::study {

namespace {

using analysis::Axis;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool position_domain(const std::string& m) { return m == "position" || m == "fourier2d"; }

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

MetricCell cell_statistics(std::span<const double> before, std::span<const double> after) {
  MetricCell mc;
  const std::size_t R = before.size();
  double sb = 0, sa = 0, sd = 0;
  for (std::size_t r = 0; r < R; ++r) sb += before[r], sa += after[r], sd += before[r] - after[r];
  const double n = double(R);
  mc.before = sb / n;
  mc.after = sa / n;
  mc.improvement = 1.0 - mc.after / mc.before;
  mc.change = sd / n;
  if (R >= 2) {
    double ss = 0;  // two-pass variance of the changes
    for (std::size_t r = 0; r < R; ++r) ss += (before[r] - after[r] - mc.change) * (before[r] - after[r] - mc.change);
    mc.change_se = std::sqrt(ss / (n - 1) / n);
    mc.significant = std::abs(mc.change) > 2.0 * mc.change_se ? 1 : 0;
  } else {
    mc.change_se = kNaN;
    mc.significant = -1;
  }
  return mc;
}

namespace detail {
std::vector<Combo> policy_combos(const FieldGridScenario& s) {
  std::vector<Combo> c{{"none", "-"}};
  for (const auto& m : s.methods)
    for (const char* p : {"centre", "point", "field"})
      if (!(m == "fourier2d" && std::string(p) == "point")) c.push_back({p, m});
  return c;
}
}  // namespace detail

const char* metric_name(GridMetric m) {
  return m == GridMetric::StdDx ? "std_dx" : m == GridMetric::Rms ? "rms" : "sigma";
}

const MetricCell* CellResult::metric(GridMetric m) const {
  if (m == GridMetric::StdDx) return &std_dx;
  const auto& o = m == GridMetric::Rms ? rms : sigma;
  return o ? &*o : nullptr;
}

double FieldGridScenario::x_deg(int ix) const { return -grid.width_deg / 2 + (ix + 0.5) * grid.width_deg / grid.nx; }
double FieldGridScenario::y_deg(int iy) const { return -grid.height_deg / 2 + (iy + 0.5) * grid.height_deg / grid.ny; }

namespace {
std::vector<int> calibration_indices(int n, int c) {
  std::vector<int> out;
  if (c == 1) return {n / 2};
  for (int k = 0; k < c; ++k) out.push_back(int(std::lround(double(k) * (n - 1) / (c - 1))));
  return out;
}
}  // namespace

std::vector<int> FieldGridScenario::calibration_x() const { return calibration_indices(grid.nx, grid.calibration_nx); }
std::vector<int> FieldGridScenario::calibration_y() const { return calibration_indices(grid.ny, grid.calibration_ny); }
bool FieldGridScenario::is_calibration(int ix, int iy) const {
  const auto cx = calibration_x(), cy = calibration_y();
  return std::find(cx.begin(), cx.end(), ix) != cx.end() && std::find(cy.begin(), cy.end(), iy) != cy.end();
}

// ---------------------------------------------------------------- scenario

FieldGridScenario parse_fieldgrid_scenario(const std::string& text, const std::string& file_name,
                                           const std::string& base_dir, const std::vector<scene::Override>& overrides) {
  const scene::Document doc = scene::make_document(text, file_name, overrides, base_dir);
  const scene::ParamTable root(doc, file_name);
  root.set_driver("starsim fieldgrid", scene::all_sections());
  const scene::ParamTable comp = root.sub("compensation");
  for (const char* k : {"reference_x", "reference_y", "model", "form"})
    if (comp.has(k)) comp.fail(k, "not used by the field grid (its policies fix where each model is fitted)");
  FieldGridScenario s;
  s.ms = experiments::parse_microstep_tables(root, doc.text, file_name, base_dir, false);
  // Methods: the field grid's subset (the micro-step default list includes "integrated").
  if (comp.has("methods")) {
    for (const auto& m : s.ms.compensation.methods)
      if (const auto* d = analysis::find_compensation_method(m); !d || !d->field_grid)
        comp.fail("methods", "'" + m + "' is not used by the field grid (use " + analysis::compensation_method_list(true) + ")");
    s.methods = s.ms.compensation.methods;
  } else {
    s.methods = {"polynomial", "sine", "position", "fourier2d"};
  }
  s.ms.compensation.methods = s.methods;

  const scene::ParamTable g = root.sub("fieldgrid");
  FieldGridParams& p = s.grid;
  auto odd = [&](const char* key, int def, int lo, int hi) {
    const int v = int(g.get_int_in(key, def, lo, hi));
    if (v % 2 == 0) g.fail(key, "must be odd, so that the grid has the centre (0, 0) as the seed's centre point");
    return v;
  };
  p.nx = odd("nx", p.nx, 1, 41);
  p.ny = odd("ny", p.ny, 1, 41);
  const optics::Camera cam = s.ms.base.camera_model();
  const auto& sensor = s.ms.base.detector.sensor;
  const double fov_x = cam.field_angles(sensor.width_px - 0.5, cam.principal_y_px()).x_deg -
                       cam.field_angles(-0.5, cam.principal_y_px()).x_deg;
  const double fov_y = cam.field_angles(cam.principal_x_px(), sensor.height_px - 0.5).y_deg -
                       cam.field_angles(cam.principal_x_px(), -0.5).y_deg;
  p.width_deg = g.get_double_in("width_deg", fov_x, 1e-6, 160.0, "deg");
  p.height_deg = g.get_double_in("height_deg", fov_y, 1e-6, 160.0, "deg");
  p.calibration_nx = odd("calibration_nx", std::min(p.calibration_nx, p.nx), 1, p.nx);
  p.calibration_ny = odd("calibration_ny", std::min(p.calibration_ny, p.ny), 1, p.ny);
  const int max_degree = std::min(p.calibration_nx, p.calibration_ny) - 1;
  p.field_degree = int(g.get_int_in("field_degree", std::min(p.field_degree, max_degree), 0, 6));
  if (p.field_degree > max_degree)
    g.fail("field_degree", "a degree-" + std::to_string(p.field_degree) + " polynomial in field position needs a " +
                               "calibration grid of at least " + std::to_string(p.field_degree + 1) + " x " +
                               std::to_string(p.field_degree + 1) + " points (calibration_nx x calibration_ny is " +
                               std::to_string(p.calibration_nx) + " x " + std::to_string(p.calibration_ny) + ")");
  p.field_tensor = g.get_choice("field_basis", "total", {"total", "tensor"}) == "tensor";
  p.replicates = int(g.get_int_in("replicates", p.replicates, 1, 1000));
  p.start_ux = g.get_double_in("start_ux", p.start_ux, 0.0, 0.999999, "px");
  p.start_uy = g.get_double_in("start_uy", p.start_uy, 0.0, 0.999999, "px");
  if (const auto c = g.opt_doubles("cross_offsets")) {
    std::set<long long> distinct;
    for (double v : *c) {
      if (!(v >= 0.0 && v < 1.0)) g.fail("cross_offsets", "offsets are sub-pixel coordinates in [0, 1) px, got " + num(v));
      distinct.insert(std::llround(v * 1e6));
    }
    if (distinct.size() != c->size()) g.fail("cross_offsets", "an offset is listed twice");
    p.cross_offsets = *c;
  }
  const bool f2d = std::find(s.methods.begin(), s.methods.end(), "fourier2d") != s.methods.end();
  if (f2d && int(p.cross_offsets.size()) < 2 * s.ms.compensation.harmonics_v + 1)
    g.fail("cross_offsets", "fourier2d with compensation.harmonics_v = " +
                                std::to_string(s.ms.compensation.harmonics_v) + " needs at least " +
                                std::to_string(2 * s.ms.compensation.harmonics_v + 1) + " offsets");
  // Headline method and metric.
  std::string def_method = s.methods.front();
  for (const auto& m : s.methods)
    if (position_domain(m)) {
      def_method = m;
      break;
    }
  p.method = g.get_string("method", def_method);
  if (std::find(s.methods.begin(), s.methods.end(), p.method) == s.methods.end())
    g.fail("method", "'" + p.method + "' is not one of compensation.methods");
  p.metric = g.get_choice("metric", position_domain(p.method) ? "rms" : "std_dx", {"rms", "sigma", "std_dx"});
  if (p.metric != "std_dx" && !position_domain(p.method))
    g.fail("metric", "'" + p.metric + "' (the true position error) needs a position-domain method; '" + p.method +
                         "' corrects steps: use metric = \"std_dx\"");
  // Every grid point's runs must fit in the frame.
  const double margin = s.ms.microstep.window_px / 2.0;
  for (int iy : {0, p.ny - 1})
    for (int ix : {0, p.nx - 1}) {
      const optics::PixelPosition px = cam.project(s.x_deg(ix), s.y_deg(iy));
      if (!(px.x_px >= margin && px.x_px <= sensor.width_px - margin && px.y_px >= margin &&
            px.y_px <= sensor.height_px - margin))
        g.fail(iy == 0 && ix == 0 ? "width_deg" : "height_deg",
               "the grid's corner cell at (" + num(s.x_deg(ix)) + ", " + num(s.y_deg(iy)) + ") deg lands at pixel (" +
                   num(px.x_px) + ", " + num(px.y_px) + "), not a half window (" + num(margin) +
                   " px) inside the frame");
    }
  // The travel must fit in the window (the micro-step loader's rule, at the grid's corner).
  {
    const double scale = cam.plate_scale(s.x_deg(p.nx - 1), s.y_deg(p.ny - 1)).tangential_arcsec_per_px;
    const double travel = (s.ms.microstep.positions - 1) * s.ms.microstep.step_arcsec / scale;
    if (travel > s.ms.microstep.window_px - 4)
      root.sub("microstep").fail("window_px", "a run travels about " + num(travel) + " px, more than the " +
                                                  std::to_string(s.ms.microstep.window_px) + " px window allows");
  }
  const std::size_t runs = std::size_t(p.replicates) *
                           (2u * std::size_t(p.nx * p.ny) +
                            (f2d ? 2u * p.cross_offsets.size() * std::size_t(p.calibration_nx * p.calibration_ny) : 0u));
  if (runs > 200000) g.fail("replicates", "the grid needs " + std::to_string(runs) + " runs; at most 200000");
  root.check_unused();
  return s;
}

FieldGridScenario load_fieldgrid_scenario(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_fieldgrid_scenario(scene::read_scenario_text(path), path,
                                  p.has_parent_path() ? p.parent_path().string() : ".", overrides);
}

// ---------------------------------------------------------------- plan

std::vector<GridRun> plan_fieldgrid_runs(const FieldGridScenario& s) {
  const FieldGridParams& p = s.grid;
  const bool f2d = std::find(s.methods.begin(), s.methods.end(), "fourier2d") != s.methods.end();
  std::vector<GridRun> out;
  auto add = [&](int r, int ix, int iy, Axis a, int cross) {
    GridRun g;
    g.replicate = r;
    g.ix = ix;
    g.iy = iy;
    g.axis = a;
    g.cross = cross;
    experiments::RunSpec& spec = g.spec;
    // Built in steps (GCC 12's -Wrestrict misfires on chains of "lit" + std::string).
    std::string name = "r";
    name += std::to_string(r);
    name += '_';
    name += analysis::axis_name(a);
    name += '_';
    name += std::to_string(ix);
    name += '_';
    name += std::to_string(iy);
    if (cross >= 0) {
      name += "_c";
      name += std::to_string(cross);
    }
    spec.name = std::move(name);
    spec.field_deg = std::array<double, 2>{s.x_deg(ix), s.y_deg(iy)};
    spec.direction_deg = a == Axis::X ? 0.0 : 90.0;
    spec.start_ux = p.start_ux;
    spec.start_uy = p.start_uy;
    if (cross >= 0) (a == Axis::X ? spec.start_uy : spec.start_ux) = p.cross_offsets[std::size_t(cross)];
    spec.role = experiments::RunRole::Calibration;
    spec.index = int(out.size());
    out.push_back(std::move(g));
  };
  for (int r = 0; r < p.replicates; ++r) {
    for (int iy = 0; iy < p.ny; ++iy)
      for (int ix = 0; ix < p.nx; ++ix)
        for (Axis a : {Axis::X, Axis::Y}) add(r, ix, iy, a, -1);
    if (f2d)
      for (int iy : s.calibration_y())
        for (int ix : s.calibration_x())
          for (Axis a : {Axis::X, Axis::Y})
            for (std::size_t c = 0; c < p.cross_offsets.size(); ++c) add(r, ix, iy, a, int(c));
  }
  return out;
}

// ---------------------------------------------------------------- experiment

FieldGridExperiment::FieldGridExperiment(FieldGridScenario s, Monitor monitor)
    : s_(std::move(s)), runs_(plan_fieldgrid_runs(s_)), monitor_(std::move(monitor)),
      done_(std::make_shared<std::atomic<std::uint64_t>>(0)) {
  for (int r = 0; r < s_.grid.replicates; ++r) {
    replicate_.push_back(s_.ms);
    if (r > 0) replicate_.back().base.seed = derive_seed(s_.ms.base.seed, "replicate=" + std::to_string(r));
  }
}

std::vector<std::string> FieldGridExperiment::plan() const {
  std::vector<std::string> out;
  out.reserve(runs_.size());
  for (const auto& r : runs_) out.push_back(r.spec.name);
  return out;
}

std::uint64_t FieldGridExperiment::positions_to_simulate() const {
  return std::uint64_t(runs_.size()) * std::uint64_t(s_.ms.microstep.positions);
}

experiments::MeasuredRun FieldGridExperiment::run(std::size_t task) const {
  const std::uint64_t total = positions_to_simulate();
  const experiments::PositionTick tick = [&] { monitor_.progress("positions", done_->fetch_add(1) + 1, total); };
  return experiments::simulate_run(replicate_[std::size_t(runs_[task].replicate)], runs_[task].spec, tick);
}

namespace {

// The three metrics of one model on one run, before and after (NaN: not defined).
struct Values {
  double std_b = kNaN, std_a = kNaN, rms_b = kNaN, rms_a = kNaN, sig_b = kNaN, sig_a = kNaN;
};

double err_sigma(const std::vector<double>& x, const std::vector<double>& truth) {
  std::vector<double> e(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) e[i] = x[i] - truth[i];
  return analysis::sample_std(e);
}

Values uncorrected(const analysis::AxisSeries& s) {
  const analysis::RunMetrics m = analysis::uncorrected_metrics(s);
  Values v;
  v.std_b = v.std_a = m.step.std_before;
  v.rms_b = v.rms_a = m.position.rms_before;
  v.sig_b = v.sig_a = err_sigma(s.x, s.truth);
  return v;
}

Values evaluate_model(const analysis::CompensationModel& model, const analysis::AxisSeries& s) {
  const analysis::RunMetrics m = analysis::evaluate(model, s);
  Values v;
  v.std_b = m.step.std_before;
  v.std_a = m.step.std_after;
  if (m.position.available) {
    v.rms_b = m.position.rms_before;
    v.rms_a = m.position.rms_after;
    v.sig_b = err_sigma(s.x, s.truth);
    v.sig_a = err_sigma(analysis::corrected_positions(model, s), s.truth);
  }
  return v;
}

analysis::SeriesFitParams series_params(const std::string& method, const experiments::CompensationSettings& c) {
  analysis::SeriesFitParams p;
  p.method = method == "position" ? "fourier" : method;
  p.order = c.order;
  p.harmonics = c.harmonics;
  return p;
}

analysis::ModelPtr fit_at(const std::string& method, const experiments::CompensationSettings& c,
                          std::span<const analysis::AxisSeries> runs) {
  if (method == "fourier2d") {
    analysis::Fourier2dParams fp;
    fp.harmonics_u = c.harmonics_u;
    fp.harmonics_v = c.harmonics_v;
    return analysis::fit_fourier2d(runs, fp);
  }
  if (method == "position") return analysis::fit_position_model(runs, series_params(method, c));
  return analysis::fit_step_model(runs, series_params(method, c));
}

[[noreturn]] void fit_failed(const FieldGridScenario& s, const ParamError& e, const std::string& what) {
  const std::string k = e.key();
  const std::string key = k == "field_degree"                                        ? "fieldgrid.field_degree"
                          : k == "order" || k == "harmonics" || k == "harmonics_u" || k == "harmonics_v"
                              ? "compensation." + k
                              : "compensation.methods";
  throw InputError(s.ms.base.file + ": key '" + key + "': " + what + ": " + e.reason());
}

}  // namespace

FieldGridResults FieldGridExperiment::reduce(std::vector<experiments::MeasuredRun> measured) const {
  const FieldGridScenario& s = s_;
  const FieldGridParams& p = s.grid;
  const std::vector<detail::Combo> cs = detail::policy_combos(s);
  const std::size_t ncell = std::size_t(p.nx * p.ny), ncombo = cs.size(), R = std::size_t(p.replicates);
  // Analysed series by run, in plan order.
  std::vector<analysis::AxisSeries> series(measured.size());
  starsim::parallel_for(std::size_t(0), measured.size(), [&](std::size_t i) {
    series[i] = analysis::analyse(measured[i].axis_run(runs_[i].axis));
  });
  // Index: replicate, axis, cell -> grid run; (replicate, axis, calibration cell) -> cross runs.
  auto ai = [](Axis a) { return a == Axis::X ? 0 : 1; };
  std::vector<const analysis::AxisSeries*> grid_run(R * 2 * ncell, nullptr);
  std::map<std::tuple<std::size_t, int, std::size_t>, std::vector<analysis::AxisSeries>> cross;
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    const GridRun& g = runs_[i];
    const std::size_t cell = std::size_t(g.iy * p.nx + g.ix);
    if (g.cross < 0) grid_run[(std::size_t(g.replicate) * 2 + std::size_t(ai(g.axis))) * ncell + cell] = &series[i];
    else cross[{std::size_t(g.replicate), ai(g.axis), cell}].push_back(series[i]);
  }
  // values[((r * 2 + axis) * ncell + cell) * ncombo + combo]
  std::vector<Values> values(R * 2 * ncell * ncombo);
  const auto& comp = s.ms.compensation;
  const std::size_t centre = std::size_t(s.centre_y() * p.nx + s.centre_x());
  starsim::parallel_for(std::size_t(0), R * 2, [&](std::size_t ra) {
    const std::size_t r = ra / 2;
    const Axis axis = ra % 2 == 0 ? Axis::X : Axis::Y;
    const std::string an = analysis::axis_name(axis);
    auto run_of = [&](std::size_t cell) -> const analysis::AxisSeries& { return *grid_run[ra * ncell + cell]; };
    auto cross_of = [&](std::size_t cell) -> const std::vector<analysis::AxisSeries>& {
      return cross.at({r, int(ra % 2), cell});
    };
    // Centre and field models per method.
    std::map<std::string, analysis::ModelPtr> centre_model;
    std::map<std::string, std::shared_ptr<const analysis::FieldModel>> field_model;
    for (const auto& m : s.methods) {
      try {
        centre_model[m] = m == "fourier2d" ? fit_at(m, comp, cross_of(centre))
                                           : fit_at(m, comp, std::span<const analysis::AxisSeries>(&run_of(centre), 1));
      } catch (const ParamError& e) {
        fit_failed(s, e, "fitting " + m + " at the centre (" + an + ", replicate " + std::to_string(r) + ")");
      }
      std::vector<analysis::FieldRun> fr;
      for (int iy : s.calibration_y())
        for (int ix : s.calibration_x()) {
          const std::size_t cell = std::size_t(iy * p.nx + ix);
          if (m == "fourier2d")
            for (const auto& c : cross_of(cell)) fr.push_back({&c, s.x_deg(ix), s.y_deg(iy)});
          else
            fr.push_back({&run_of(cell), s.x_deg(ix), s.y_deg(iy)});
        }
      analysis::FieldFitParams fp;
      fp.method = m;
      fp.series = series_params(m, comp);
      fp.fourier2d.harmonics_u = comp.harmonics_u;
      fp.fourier2d.harmonics_v = comp.harmonics_v;
      fp.field_degree = p.field_degree;
      fp.field_tensor = p.field_tensor;
      fp.scale_x_deg = std::max(1e-6, std::abs(s.x_deg(0)));
      fp.scale_y_deg = std::max(1e-6, std::abs(s.y_deg(0)));
      try {
        field_model[m] = analysis::fit_field_model(fr, fp);
      } catch (const ParamError& e) {
        fit_failed(s, e, "fitting the field-dependent " + m + " model (" + an + ", replicate " + std::to_string(r) + ")");
      }
    }
    for (std::size_t cell = 0; cell < ncell; ++cell) {
      const analysis::AxisSeries& run = run_of(cell);
      const double fx = s.x_deg(int(cell % std::size_t(p.nx))), fy = s.y_deg(int(cell / std::size_t(p.nx)));
      Values* v = &values[(ra * ncell + cell) * ncombo];
      for (std::size_t k = 0; k < ncombo; ++k) {
        const detail::Combo& c = cs[k];
        try {
          if (c.policy == "none") v[k] = uncorrected(run);
          else if (c.policy == "centre") v[k] = evaluate_model(*centre_model.at(c.method), run);
          else if (c.policy == "field") v[k] = evaluate_model(*field_model.at(c.method)->at(fx, fy), run);
          else v[k] = evaluate_model(*fit_at(c.method, comp, std::span<const analysis::AxisSeries>(&run, 1)), run);
        } catch (const ParamError& e) {
          fit_failed(s, e, c.policy + " " + c.method + " at (" + num(fx) + ", " + num(fy) + ") deg (" + an +
                               ", replicate " + std::to_string(r) + ")");
        }
      }
    }
  });
  // Cells: mean over replicates, change and its standard error.
  FieldGridResults out;
  out.scenario = s;
  auto cell_of = [&](std::size_t cell, int a, std::size_t k, double Values::*b, double Values::*af) {
    std::vector<double> vb(R), va(R);
    for (std::size_t r = 0; r < R; ++r) {
      const Values& v = values[((r * 2 + std::size_t(a)) * ncell + cell) * ncombo + k];
      vb[r] = v.*b;
      va[r] = v.*af;
    }
    return cell_statistics(vb, va);
  };
  for (std::size_t r = 0; r < R; ++r)
    for (int a = 0; a < 2; ++a)
      for (std::size_t k = 0; k < ncombo; ++k)
        for (GridMetric m : {GridMetric::StdDx, GridMetric::Rms, GridMetric::Sigma}) {
          if (m != GridMetric::StdDx && !(cs[k].policy == "none" || position_domain(cs[k].method))) continue;
          const auto [b, af] = m == GridMetric::StdDx ? std::pair{&Values::std_b, &Values::std_a}
                               : m == GridMetric::Rms ? std::pair{&Values::rms_b, &Values::rms_a}
                                                      : std::pair{&Values::sig_b, &Values::sig_a};
          ReplicateMean rm;
          rm.replicate = int(r);
          rm.axis = a == 0 ? Axis::X : Axis::Y;
          rm.policy = cs[k].policy;
          rm.method = cs[k].method;
          rm.metric = m;
          for (std::size_t cell = 0; cell < ncell; ++cell) {
            const Values& v = values[((r * 2 + std::size_t(a)) * ncell + cell) * ncombo + k];
            rm.before += v.*b;
            rm.after += v.*af;
          }
          rm.before /= double(ncell);
          rm.after /= double(ncell);
          out.replicate_means.push_back(std::move(rm));
        }
  for (int iy = 0; iy < p.ny; ++iy)
    for (int ix = 0; ix < p.nx; ++ix)
      for (int a = 0; a < 2; ++a)
        for (std::size_t k = 0; k < ncombo; ++k) {
          const std::size_t cell = std::size_t(iy * p.nx + ix);
          CellResult c;
          c.ix = ix;
          c.iy = iy;
          c.axis = a == 0 ? Axis::X : Axis::Y;
          c.policy = cs[k].policy;
          c.method = cs[k].method;
          c.std_dx = cell_of(cell, a, k, &Values::std_b, &Values::std_a);
          if (c.policy == "none" || position_domain(c.method)) {
            c.rms = cell_of(cell, a, k, &Values::rms_b, &Values::rms_a);
            c.sigma = cell_of(cell, a, k, &Values::sig_b, &Values::sig_a);
          }
          out.cells.push_back(std::move(c));
        }
  detail::summarise_fieldgrid(out);
  return out;
}

const CellResult* FieldGridResults::cell(int ix, int iy, Axis a, const std::string& policy,
                                         const std::string& method) const {
  for (const auto& c : cells)
    if (c.ix == ix && c.iy == iy && c.axis == a && c.policy == policy && c.method == method) return &c;
  return nullptr;
}

FieldGridResults compute_fieldgrid(const FieldGridScenario& s, const Monitor& monitor) {
  const FieldGridExperiment e(s, monitor);
  monitor.progress("positions", 0, e.positions_to_simulate());
  return e.reduce(run_tasks(e));
}

static_assert(Experiment<FieldGridExperiment>);

}  // namespace starsim::study
