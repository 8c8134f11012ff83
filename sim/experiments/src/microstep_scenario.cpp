// Loader of the micro-step scenario sections (microstep_scenario.h): the
// base scenario comes from scene::parse_scenario_tables on the same parsed
// document, so root.check_unused() below sees every key of the file.
#include "starsim/analysis/compensation_methods.h"
#include "starsim/experiments/microstep_scenario.h"

#include "starsim/analysis/compensation_json.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/detector/detector.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/photometry.h"
#include "starsim/scene/param_table.h"

namespace starsim::experiments {

std::array<double, 2> run_start_deg(const RunSpec& run) {
  if (run.field_deg) return *run.field_deg;
  const double d = run.direction_deg * M_PI / 180.0;
  return {run.tilt_deg * std::cos(d), run.tilt_deg * std::sin(d)};
}

namespace {

using scene::ParamTable;


int int_in(const ParamTable& t, const std::string& key, long long def, long long lo, long long hi) {
  return int(t.get_int_in(key, def, lo, hi));
}

std::optional<double> opt_unit(const ParamTable& t, const std::string& key) {
  const auto v = t.opt_double(key);
  if (v && !(*v >= 0.0 && *v < 1.0)) t.fail(key, "a sub-pixel coordinate must be in [0, 1)");
  return v;
}

bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

}  // namespace

// docs/physics.md section 7 (peak over full scale): full scale in electrons, (saturation - bias) x
// gain capped by the full well; the peak fraction p_max is the PSF (at the
// FOV centre) integrated over the sensitive area of the pixel it is centred on.
double peak_full_scale_electrons(const scene::Scenario& base) {
  const detector::Detector det(base.detector);
  const auto& d = base.detector;
  const double fs = std::min(d.full_well.full_well_e, (det.saturation_dn() - d.adc.bias_dn) * d.adc.gain_e_per_dn);
  const auto ap = det.aperture();
  const double cx = 0.5 * (ap.x_lo + ap.x_hi), cy = 0.5 * (ap.y_lo + ap.y_hi);
  const double p = scene::build_psf(base.psf, 0.0, 0.0)->integrate(optics::pixel_rect(0, 0, cx, cy, ap));
  return p > 0 ? fs / p : 0.0;
}

namespace {

MicrostepParams load_microstep(const ParamTable& t, const scene::Scenario& base) {
  MicrostepParams m;
  m.step_arcsec = t.get_double("step_arcsec", m.step_arcsec);
  if (!(m.step_arcsec > 0.0)) t.fail("step_arcsec", "the turntable step must be > 0 arcsec");
  if (m.step_arcsec > 3600.0) t.fail("step_arcsec", "must be at most 3600 arcsec (1 deg)");
  const auto travel = t.opt_double("travel_px");
  if (travel && t.has("positions")) t.fail("travel_px", "give positions or travel_px, not both");
  if (travel) {
    if (!(*travel > 0.0)) t.fail("travel_px", "must be > 0 px");
    // Travel on the optical axis: plate scale at the principal point.
    const double scale = base.camera_model().plate_scale(0.0, 0.0).radial_arcsec_per_px;
    const double n = std::floor(*travel * scale / m.step_arcsec + 1e-9) + 1.0;
    if (n < 3) t.fail("travel_px", "gives fewer than 3 positions at this step");
    if (n > 100000) t.fail("travel_px", "gives more than 100000 positions at this step");
    m.positions = int(n);
  } else {
    m.positions = int_in(t, "positions", m.positions, 3, 100000);
  }
  m.frames_per_position = int_in(t, "frames_per_position", m.frames_per_position, 1, 10000);
  if (std::uint64_t(m.positions) * std::uint64_t(m.frames_per_position) > 100000000ull)
    t.fail("frames_per_position", "positions x frames_per_position must be at most 1e8");
  m.turntable_error_arcsec = t.get_double("turntable_error_arcsec", m.turntable_error_arcsec);
  if (!(m.turntable_error_arcsec >= 0.0)) t.fail("turntable_error_arcsec", "must be >= 0");
  m.window_px = int_in(t, "window_px", m.window_px, 3, 4096);
  if (m.window_px > base.detector.sensor.width_px || m.window_px > base.detector.sensor.height_px)
    t.fail("window_px", "the window must fit in the " + std::to_string(base.detector.sensor.width_px) + " x " +
                            std::to_string(base.detector.sensor.height_px) + " frame");
  const auto e = t.opt_double("electrons"), mag = t.opt_double("magnitude"), peak = t.opt_double("peak_full_scale");
  if (int(bool(e)) + int(bool(mag)) + int(bool(peak)) > 1)
    t.fail(e ? "electrons" : "magnitude", "give one of electrons, magnitude or peak_full_scale");
  if (!e && !mag && !peak)
    t.fail("electrons", "the star needs electrons (per exposure), magnitude or peak_full_scale");
  if (e) {
    if (!(*e > 0.0 && *e <= scene::kMaxElectrons))
      t.fail("electrons", "must be in (0, 1e+15] e- per exposure, got " + scene::message_number(*e));
    m.electrons = *e;
    m.brightness_key = "microstep.electrons";
  } else if (mag) {
    if (*mag < -30 || *mag > 40) t.fail("magnitude", "must be in -30..40");
    m.electrons = optics::Photometry(base.photometry).electrons(*mag, base.exposure_s);
    if (!(m.electrons > 0.0)) t.fail("magnitude", "gives no electrons (exposure_s = 0?)");
    if (!(m.electrons <= scene::kMaxElectrons)) t.fail("magnitude", "gives more than 1e+15 e- per exposure");
    m.brightness_key = "microstep.magnitude";
  } else {
    if (!(*peak > 0.0 && *peak <= 1e6)) t.fail("peak_full_scale", "must be in (0, 1e6], got " + scene::message_number(*peak));
    m.electrons = *peak * peak_full_scale_electrons(base);
    if (!(m.electrons > 0.0 && m.electrons <= scene::kMaxElectrons))
      t.fail("peak_full_scale", "gives " + scene::message_number(m.electrons) + " e- per exposure, outside (0, 1e+15]");
    m.brightness_key = "microstep.peak_full_scale";
  }
  const std::string img = t.get_choice("image", "dn", {"dn", "mean_dn", "mean_electrons"});
  m.image = img == "dn" ? ImageKind::Dn : img == "mean_dn" ? ImageKind::MeanDn : ImageKind::MeanElectrons;
  return m;
}

RunSpec load_run(const ParamTable& t, int index, const scene::Scenario& base, const MicrostepParams& m,
                 const ParamTable& mt, const std::string& base_dir) {
  RunSpec r;
  r.index = index;
  const auto name = t.opt_string("name");
  if (!name) t.fail("name", "every [[microstep.run]] needs a name");
  if (!valid_name(*name)) t.fail("name", "'" + *name + "': use 1-64 letters, digits, '_' or '-'");
  r.name = *name;
  r.tilt_deg = t.get_double("tilt_deg", r.tilt_deg);
  if (std::abs(r.tilt_deg) >= 80.0) t.fail("tilt_deg", "must be within +-80 deg");
  if (t.has("field_x_deg") || t.has("field_y_deg")) {
    const std::string key = t.has("field_x_deg") ? "field_x_deg" : "field_y_deg";
    if (t.has("tilt_deg"))
      t.fail(key, "give the start either as field_x_deg / field_y_deg or as tilt_deg along the direction, not both");
    const double fx = t.get_double_in("field_x_deg", 0.0, -80.0, 80.0, "deg");
    const double fy = t.get_double_in("field_y_deg", 0.0, -80.0, 80.0, "deg");
    r.field_deg = std::array<double, 2>{fx, fy};
  }
  r.direction_deg = t.get_double("direction_deg", r.direction_deg);
  if (std::abs(r.direction_deg) > 360.0) t.fail("direction_deg", "must be within +-360 deg");
  if (t.has("step_arcsec")) r.step_arcsec = t.get_double_in("step_arcsec", m.step_arcsec, 1e-6, 3600.0, "arcsec");
  {
    const auto [fx, fy] = run_start_deg(r);
    const optics::PixelPosition p = base.camera_model().project(fx, fy);
    const auto& sensor = base.detector.sensor;
    if (!(p.x_px >= 0 && p.x_px <= sensor.width_px - 1 && p.y_px >= 0 && p.y_px <= sensor.height_px - 1)) {
      std::ostringstream os;
      os << "puts the run's start at pixel (" << p.x_px << ", " << p.y_px << "), outside the " << sensor.width_px
         << " x " << sensor.height_px << " frame";
      t.fail(r.field_deg ? (t.has("field_x_deg") ? "field_x_deg" : "field_y_deg")
                         : t.has("tilt_deg") ? "tilt_deg" : "direction_deg",
             os.str());
    }
    // The travel must fit in the window (with 4 px to spare, as run_window checks exactly).
    const double scale = base.camera_model().plate_scale(fx, fy).radial_arcsec_per_px;
    const double travel = (m.positions - 1) * run_step_arcsec(m, r) / scale;
    if (travel > m.window_px - 4) {
      std::ostringstream os;
      os << "run '" << t.get_string("name", "") << "' travels about " << std::setprecision(3) << travel
         << " px (positions x step / plate scale), more than the " << m.window_px << " px window allows";
      mt.fail("window_px", os.str());
    }
  }
  r.start_ux = opt_unit(t, "start_ux");
  r.start_uy = opt_unit(t, "start_uy");
  r.psf_sigma_px = t.opt_double("psf_sigma_px");
  if (r.psf_sigma_px) {
    if (!(*r.psf_sigma_px > 0.0 && *r.psf_sigma_px <= 100.0)) t.fail("psf_sigma_px", "must be in (0, 100] px");
    if (base.psf.model != scene::PsfModel::Gaussian)
      t.fail("psf_sigma_px", "overrides the sigma of a gaussian [psf]; this scenario's PSF is not gaussian");
  }
  const std::string role = t.get_choice("role", "evaluation", {"calibration", "evaluation"});
  r.role = role == "calibration" ? RunRole::Calibration : RunRole::Evaluation;
  if (const auto csv = t.opt_string("frames_csv")) {
    if (csv->empty()) t.fail("frames_csv", "must name a CSV file");
    std::filesystem::path p(*csv);
    if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
    r.frames_csv = p.lexically_normal().string();
  }
  return r;
}

analysis::NoiseModel noise_model(const MicrostepScenario& s) {
  const auto& d = s.base.detector;
  analysis::NoiseModel n;
  if (s.microstep.image == ImageKind::MeanElectrons) {
    n.gain_e_per_dn = 1.0;
    n.offset_dn = 0.0;
    n.read_noise_dn = d.noise.read_noise_e;
    n.quantization_dn2 = 1e-12;
    n.saturation_dn = d.full_well.full_well_e;
  } else {
    n = dn_noise_model(d);
  }
  return n;
}

// Background level of an empty pixel in the image's unit.
double background_level(const MicrostepScenario& s) {
  const auto& d = s.base.detector;
  const double e = (d.noise.background_e_per_px_s + d.dark.mean_rate_e_per_s()) * s.base.exposure_s;
  if (s.microstep.image == ImageKind::MeanElectrons) return e;
  return d.adc.bias_dn + e / d.adc.gain_e_per_dn;
}

CentroidSettings load_centroid(const ParamTable& t, const MicrostepScenario& s) {
  CentroidSettings c;
  c.method = t.get_choice("method", c.method, {"threshold_cog", "cog", "squared_cog", "windowed_cog", "gauss_fit"});
  const auto thr = t.opt_double("threshold_dn");
  const std::string rule = t.get_choice("threshold", thr ? "fixed" : "k_sigma", {"fixed", "k_sigma", "none"});
  c.threshold = rule == "fixed" ? ThresholdRule::Fixed : rule == "k_sigma" ? ThresholdRule::KSigma : ThresholdRule::None;
  if (c.threshold == ThresholdRule::Fixed && !thr) t.fail("threshold", "threshold = \"fixed\" needs threshold_dn");
  if (c.threshold != ThresholdRule::Fixed && thr) t.fail("threshold_dn", "only used with threshold = \"fixed\"");
  if (thr) c.threshold_dn = *thr;
  const auto k = t.opt_double("k_sigma");
  if (k && c.threshold != ThresholdRule::KSigma) t.fail("k_sigma", "only used with threshold = \"k_sigma\"");
  if (k) {
    if (!(*k > 0.0 && *k <= 1000.0)) t.fail("k_sigma", "must be in (0, 1000]");
    c.k_sigma = *k;
  }
  c.roi_half_px = int_in(t, "roi_half_px", 0, 0, 2048);
  const double bg = t.get_double("background_dn", background_level(s));
  const double sigma = t.get_double("sigma_px", 0.0);
  if (!(sigma >= 0.0 && sigma <= 100.0)) t.fail("sigma_px", "must be in [0, 100] px");
  const bool has_sigma_mode = t.has("sigma_mode");
  const std::string sigma_mode = t.get_choice("sigma_mode", "free", {"free", "fixed", "elliptical"});
  const analysis::NoiseModel noise = noise_model(s);
  const double inf = std::numeric_limits<double>::infinity();
  const bool fixed = c.threshold == ThresholdRule::Fixed;
  const double thr_value = fixed ? c.threshold_dn : 0.0;  // threshold_cog / squared_cog: M, or 0
  const double thr_or_all = fixed ? c.threshold_dn : -inf; // cog / windowed_cog: no cut without one
  auto only = [&](bool ok, const char* key) {
    if (!ok && t.has(key)) t.fail(key, "not used by method '" + c.method + "'");
  };
  only(c.method == "cog" || c.method == "windowed_cog" || c.method == "gauss_fit", "background_dn");
  only(c.method == "windowed_cog" || c.method == "gauss_fit", "sigma_px");
  only(c.method == "gauss_fit" || !has_sigma_mode, "sigma_mode");
  try {
    if (c.method == "threshold_cog") {
      analysis::ThresholdCogParams p;
      p.threshold_dn = thr_value;
      p.noise = noise;
      p.validate();
      c.params = p;
    } else if (c.method == "squared_cog") {
      analysis::SquaredCogParams p;
      p.threshold_dn = thr_value;
      p.noise = noise;
      p.validate();
      c.params = p;
    } else if (c.method == "cog") {
      analysis::CogParams p;
      p.threshold_dn = thr_or_all;
      p.background_dn = bg;
      p.noise = noise;
      p.validate();
      c.params = p;
    } else if (c.method == "windowed_cog") {
      analysis::WindowedCogParams p;
      p.threshold_dn = thr_or_all;
      p.background_dn = bg;
      p.sigma_px = sigma;
      p.noise = noise;
      p.validate();
      c.params = p;
    } else {
      analysis::GaussFitParams p;
      p.sigma_mode = analysis::parse_gauss_sigma_mode(sigma_mode);
      p.sigma_px = sigma;
      p.background_dn = bg;
      p.noise = noise;
      p.validate();
      c.params = p;
    }
  } catch (const ParamError& e) {
    const std::string key = e.key() == "threshold_dn" || e.key() == "sigma_px" || e.key() == "background_dn" ||
                                    e.key() == "sigma_mode"
                                ? e.key()
                                : "method";
    t.fail(key, e.reason());
  }
  return c;
}

CompensationSettings load_compensation(const ParamTable& t, const MicrostepScenario& s) {
  CompensationSettings c;
  c.order = int_in(t, "order", c.order, 0, 30);
  c.harmonics = int_in(t, "harmonics", c.harmonics, 1, 30);
  c.harmonics_u = int_in(t, "harmonics_u", c.harmonics_u, 0, 30);
  c.harmonics_v = int_in(t, "harmonics_v", c.harmonics_v, 0, 30);
  c.form = t.get_choice("form", c.form, {"measured", "linear"});
  if (const auto m = t.opt_strings("methods")) {
    std::set<std::string> seen;
    for (const auto& x : *m) {
      if (!analysis::find_compensation_method(x))
        t.fail("methods", "'" + x + "' is not one of " + analysis::compensation_method_list());
      if (!seen.insert(x).second) t.fail("methods", "'" + x + "' is listed twice");
    }
    if (m->empty() && !t.has("model")) t.fail("methods", "list at least one method (or give a model)");
    c.methods = *m;
  }
  if (const auto file = t.opt_string("model")) {
    if (file->empty()) t.fail("model", "must name a model JSON file");
    std::filesystem::path p(*file);
    if (p.is_relative()) p = std::filesystem::path(s.base_dir) / p;
    c.model_file = p.lexically_normal().string();
    try {
      const nlohmann::json j = analysis::load_json_file(c.model_file);
      if (j.is_object() && j.value("format", "") == "starsim.compensation_model") {
        const analysis::ModelPtr m = analysis::model_from_json(j).model;
        (m->axis() == analysis::Axis::X ? c.model_x : c.model_y) = m;
      } else {
        const analysis::CorrectionSet set = analysis::correction_set_from_json(j).set;
        c.model_x = set.x;
        c.model_y = set.y;
      }
    } catch (const ParamError& e) {
      t.fail("model", c.model_file + ": key '" + e.key() + "': " + e.reason());
    } catch (const InputError& e) {
      t.fail("model", e.what());
    } catch (const nlohmann::json::exception& e) {
      t.fail("model", c.model_file + ": " + e.what());
    }
    c.methods.push_back("model");
  }
  if (c.wants("integrated") && !c.wants("polynomial"))
    t.fail("methods", "\"integrated\" integrates the polynomial step fit: list \"polynomial\" too");
  auto reference = [&](const char* key, bool along_x) {
    if (const auto name = t.opt_string(key)) {
      const RunSpec* r = s.find_run(*name);
      if (!r) t.fail(key, "no run named '" + *name + "'");
      const RunAxes a = run_axes(*r);
      if ((along_x && (!a.x || a.y)) || (!along_x && (!a.y || a.x)))
        t.fail(key, "run '" + *name + "' must move along " + (along_x ? "x only" : "y only"));
      return *name;
    }
    for (const auto& r : s.runs) {
      const RunAxes a = run_axes(r);
      if (r.role == RunRole::Calibration && (along_x ? (a.x && !a.y) : (a.y && !a.x))) return r.name;
    }
    return std::string();
  };
  c.reference_x = reference("reference_x", true);
  c.reference_y = reference("reference_y", false);
  return c;
}

ReportSettings load_report(const ParamTable& t, const MicrostepScenario& s) {
  ReportSettings r;
  auto run_key = [&](const char* key, bool need_x, bool diagonal) {
    const auto name = t.opt_string(key);
    if (!name) return std::string();
    const RunSpec* run = s.find_run(*name);
    if (!run) t.fail(key, "no run named '" + *name + "'");
    const RunAxes a = run_axes(*run);
    if (diagonal && !(a.x && a.y)) t.fail(key, "run '" + *name + "' must move along both x and y");
    if (need_x && !a.x) t.fail(key, "run '" + *name + "' must move along x");
    return *name;
  };
  r.table1_centre = run_key("table1_centre", true, false);
  r.table1_edge = run_key("table1_edge", true, false);
  r.table1_diagonal = run_key("table1_diagonal", false, true);
  r.plots = t.get_bool("plots", r.plots);
  if (t.has_table("reference")) {
    const ParamTable ref = t.sub("reference");
    r.reference_name = ref.get_string("name", "reference");
    if (r.reference_name.empty()) ref.fail("name", "give the name the report calls the figures by");
    r.reference_note = ref.get_string("note", "");
    const char* rows[3] = {"centre", "edge", "diagonal"};
    const std::string* runs[3] = {&r.table1_centre, &r.table1_edge, &r.table1_diagonal};
    for (int i = 0; i < 3; ++i) {
      if (!ref.has_table(rows[i])) continue;
      if (runs[i]->empty())
        ref.fail(rows[i], std::string("a reference for a row without its run (give table1_") + rows[i] + ")");
      const ParamTable q = ref.sub(rows[i]);
      const double nan = std::numeric_limits<double>::quiet_NaN();
      auto std_px = [&](const char* k) { return q.opt_double_in(k, 0.0, 1e3, "px").value_or(nan); };
      auto fraction = [&](const char* k) { return q.opt_double_in(k, -1e6, 1.0).value_or(nan); };
      r.reference[i] = ReferenceRow{std_px("before"), std_px("polynomial_after"), fraction("polynomial_improvement"),
                                    std_px("sine_after"), fraction("sine_improvement")};
    }
  }
  return r;
}

}  // namespace

bool CompensationSettings::wants(const std::string& m) const {
  return std::find(methods.begin(), methods.end(), m) != methods.end();
}

const RunSpec* MicrostepScenario::find_run(const std::string& name) const {
  for (const auto& r : runs)
    if (r.name == name) return &r;
  return nullptr;
}

const RunSpec& MicrostepScenario::run(const std::string& name) const {
  if (const RunSpec* r = find_run(name)) return *r;
  throw InputError(base.file + ": no micro-step run named '" + name + "'");
}

RunAxes run_axes(const RunSpec& r) {
  const double d = r.direction_deg * M_PI / 180.0;
  return {std::abs(std::cos(d)) > 1e-9, std::abs(std::sin(d)) > 1e-9};
}

MicrostepScenario parse_microstep_tables(const ParamTable& root, const std::string& text, const std::string& file_name,
                                         const std::string& base_dir, bool runs_from_file) {
  MicrostepScenario s;
  s.base_dir = base_dir;
  s.base = scene::parse_scenario_tables(root, text, file_name, base_dir);
  if (root.has("star"))
    root.fail("star", "a micro-step scenario has one star, set by [microstep] electrons or magnitude: remove [[star]]");
  if (root.sub("scene").has("frames"))
    root.sub("scene").fail("frames", "not used by the micro-step experiment: set microstep.frames_per_position");

  const ParamTable m = root.sub("microstep");
  s.microstep = load_microstep(m, s.base);
  if (runs_from_file) {
    const auto runs = m.tables("run");
    if (runs.empty()) m.fail("run", "add at least one [[microstep.run]]");
    std::set<std::string> names;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      RunSpec r = load_run(runs[i], int(i), s.base, s.microstep, m, base_dir);
      if (!names.insert(r.name).second) runs[i].fail("name", "run name '" + r.name + "' is used twice");
      s.runs.push_back(std::move(r));
    }
    if (s.runs.size() > 4096) m.fail("run", "at most 4096 runs");
  } else if (m.has("run")) {
    m.fail("run", "this command makes its own runs: remove [[microstep.run]]");
  }
  s.centroid = load_centroid(root.sub("centroid"), s);
  s.compensation = load_compensation(root.sub("compensation"), s);
  if (runs_from_file) s.report = load_report(root.sub("report"), s);
  return s;
}

MicrostepScenario parse_microstep_scenario(const std::string& text, const std::string& file_name,
                                           const std::string& base_dir,
                                           const std::vector<scene::Override>& overrides) {
  const scene::Document doc = scene::make_document(text, file_name, overrides, base_dir);
  const ParamTable root(doc, file_name);
  root.set_driver("starsim microstep", scene::all_sections());
  MicrostepScenario s = parse_microstep_tables(root, doc.text, file_name, base_dir, true);
  root.check_unused();
  return s;
}

MicrostepScenario load_microstep_scenario(const std::string& path, const std::vector<scene::Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_microstep_scenario(scene::read_scenario_text(path), path,
                                  p.has_parent_path() ? p.parent_path().string() : ".", overrides);
}

analysis::NoiseModel dn_noise_model(const detector::DetectorParams& d) {
  analysis::NoiseModel n;
  n.gain_e_per_dn = d.adc.gain_e_per_dn;
  n.offset_dn = d.adc.bias_dn;
  n.read_noise_dn = d.noise.read_noise_e / d.adc.gain_e_per_dn;
  n.quantization_dn2 = 1.0 / 12.0;
  n.saturation_dn = detector::Detector(d).saturation_dn();
  return n;
}

}  // namespace starsim::experiments
