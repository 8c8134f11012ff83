#include "starsim/scene/scenario.h"

#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>
#include <set>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/run_inputs.h"
#include "starsim/io/frames.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/param_table.h"

namespace starsim::scene {

namespace {

constexpr double kMm = 1e-3, kUm = 1e-6, kNm = 1e-9;
// Bytes per pixel the render driver holds for the full frame (parse_scenario).
constexpr double kRenderBytesPerPixel = 40.0;

std::string num(double v) { return message_number(v); }

// Model parameter names -> the keys a scenario spells (units in the name).
using Renames = std::initializer_list<std::pair<const char*, const char*>>;
std::string user_key(const std::string& k, Renames renames) {
  for (const auto& [from, to] : renames)
    if (k == from) return to;
  return k;
}

// Runs validate() and turns its ParamError into a file/line error about the
// key the user wrote in table t (renames map model names to scenario keys).
template <class F>
void validate_in(const F& validate, const ParamTable& t, Renames renames = {}) {
  try {
    validate();
  } catch (const ParamError& e) {
    t.fail(user_key(e.key(), renames), e.reason());
  }
}

// Optional positive number, at most `max` (same unit).
std::optional<double> opt_positive(const ParamTable& t, const std::string& key, double max, const std::string& unit) {
  const auto v = t.opt_double(key);
  if (v && !(*v > 0 && *v <= max))
    t.fail(key, "must be in (0, " + num(max) + "] " + unit + ", got " + num(*v));
  return v;
}

// ---- [camera] -------------------------------------------------------------
// The frame size goes to the sensor (its one home), the rest to the camera.
optics::CameraParams load_camera(const ParamTable& t, detector::SensorParams& sensor) {
  optics::CameraParams c;
  sensor.width_px = int(t.get_int_in("width_px", sensor.width_px, 1, 65536));
  sensor.height_px = int(t.get_int_in("height_px", sensor.height_px, 1, 65536));
  if (const auto pitch = opt_positive(t, "pixel_pitch_um", 1000.0, "um")) c.pixel_pitch_m = *pitch * kUm;
  const auto f = opt_positive(t, "focal_length_mm", 1e5, "mm");
  const auto fov = t.opt_double("fov_x_deg");
  if (f && fov) t.fail("fov_x_deg", "give either focal_length_mm or fov_x_deg, not both");
  if (!f && !fov) t.fail("focal_length_mm", "the camera needs focal_length_mm (with pixel_pitch_um) or fov_x_deg");
  if (f) {
    c.focal_length_m = *f * kMm;
    if (!c.pixel_pitch_m) t.fail("focal_length_mm", "focal_length_mm needs pixel_pitch_um");
  }
  if (fov) c.fov_x_deg = *fov;
  c.principal_x_px = t.opt_double_in("principal_x_px", -kMaxPositionPx, kMaxPositionPx, "px");
  c.principal_y_px = t.opt_double_in("principal_y_px", -kMaxPositionPx, kMaxPositionPx, "px");
  c.k1 = t.get_double("k1", 0.0);
  c.k2 = t.get_double("k2", 0.0);
  // A law by name, or a table of (field height deg, factor) pairs.
  bool named = true;
  try {
    (void)t.opt_string("relative_illumination");
  } catch (const InputError&) {
    named = false;  // not a string: read as a table (whose reader names what is wrong with it)
  }
  if (!named) {
    c.illumination = optics::CameraParams::Illumination::Table;
    c.illumination_table = *t.opt_pairs("relative_illumination");
  } else {
    c.illumination = t.get_choice("relative_illumination", "none", {"none", "cos4"}) == "cos4"
                         ? optics::CameraParams::Illumination::Cos4
                         : optics::CameraParams::Illumination::None;
  }
  validate_in([&] { c.validate(sensor.size()); }, t,
              {{"focal_length_m", "focal_length_mm"},
               {"pixel_pitch_m", "pixel_pitch_um"},
               {"illumination_table", "relative_illumination"}});
  return c;
}

// ---- [photometry] -----------------------------------------------------------
optics::PhotometryParams load_photometry(const ParamTable& t) {
  optics::PhotometryParams p;
  p.zero_point_photons_per_s_m2 = t.get_double("zero_point_photons_per_s_m2", p.zero_point_photons_per_s_m2);
  p.aperture_m = t.get_double("aperture_mm", p.aperture_m / kMm) * kMm;
  p.transmission = t.get_double("transmission", p.transmission);
  p.qe = t.get_double("qe", p.qe);
  p.band_factor = t.get_double("band_factor", p.band_factor);
  validate_in([&] { p.validate(); }, t, {{"aperture_m", "aperture_mm"}});
  return p;
}

// ---- [psf] --------------------------------------------------------------------
void load_gaussian(const ParamTable& t, optics::GaussianParams& g) {
  const auto sigma = t.opt_double("sigma_px"), fwhm = t.opt_double("fwhm_px");
  const auto sx = t.opt_double("sigma_x_px"), sy = t.opt_double("sigma_y_px");
  const auto fx = t.opt_double("fwhm_x_px"), fy = t.opt_double("fwhm_y_px");
  const int given = int(bool(sigma)) + int(bool(fwhm)) + int(sx || sy) + int(fx || fy);
  if (given > 1) t.fail(sigma ? "sigma_px" : "fwhm_px",
                        "give one of sigma_px, fwhm_px, sigma_x_px/sigma_y_px, fwhm_x_px/fwhm_y_px");
  if (sigma) g = optics::GaussianParams::circular(*sigma);
  if (fwhm) g = optics::GaussianParams::circular(optics::GaussianParams::sigma_from_fwhm(*fwhm));
  if (sx || sy) {
    if (!sx || !sy) t.fail(sx ? "sigma_y_px" : "sigma_x_px", "sigma_x_px and sigma_y_px go together");
    g.sigma_x_px = *sx;
    g.sigma_y_px = *sy;
  }
  if (fx || fy) {
    if (!fx || !fy) t.fail(fx ? "fwhm_y_px" : "fwhm_x_px", "fwhm_x_px and fwhm_y_px go together");
    g.sigma_x_px = optics::GaussianParams::sigma_from_fwhm(*fx);
    g.sigma_y_px = optics::GaussianParams::sigma_from_fwhm(*fy);
  }
  g.angle_deg = t.get_double("angle_deg", g.angle_deg);
  // Report against the key the user wrote.
  auto written = [&](const std::string& k) {
    if (sigma) return std::string("sigma_px");
    if (fwhm) return std::string("fwhm_px");
    if (fx && k != "angle_deg") return std::string(k == "sigma_x_px" ? "fwhm_x_px" : "fwhm_y_px");
    return k;
  };
  try {
    g.validate();
  } catch (const ParamError& e) {
    t.fail(written(e.key()), e.reason());
  }
  for (const auto& [k, v] : {std::pair{"sigma_x_px", g.sigma_x_px}, std::pair{"sigma_y_px", g.sigma_y_px}})
    if (v > kMaxPsfWidthPx)
      t.fail(written(k), "a Gaussian sigma must be at most " + num(kMaxPsfWidthPx) + " px, got " + num(v) +
                             " px (a star that wide would cover millions of pixels)");
}

void load_airy(const ParamTable& t, const Scenario& s, optics::AiryParams& a) {
  a.wavelength_m = t.get_double_in("wavelength_nm", 550.0, 50.0, 50000.0, "nm") * kNm;
  a.aperture_m = opt_positive(t, "aperture_mm", 1e5, "mm").value_or(s.photometry.aperture_m / kMm) * kMm;
  a.obscuration = t.get_double("obscuration", 0.0);
  if (!s.camera.pixel_pitch_m)
    t.fail("model", "diffraction PSFs need the pixel size: set camera.pixel_pitch_um");
  a.pixel_pitch_m = *s.camera.pixel_pitch_m;
  a.focal_length_m = s.camera.focal_length_px(s.detector.sensor.size()) * a.pixel_pitch_m;
  validate_in([&] { a.validate(); }, t, {{"aperture_m", "aperture_mm"}, {"wavelength_m", "wavelength_nm"}});
  // The Airy pattern must be resolvable and renderable: first dark ring 0.01 .. kMaxPsfWidthPx px.
  const double zero = a.first_zero_px();
  if (!(zero >= 0.01 && zero <= kMaxPsfWidthPx))
    t.fail(t.has("aperture_mm") ? "aperture_mm" : "wavelength_nm",
           "puts the first Airy dark ring at " + num(zero) + " px (1.22 lambda N / pitch); it must be in [0.01, " +
               num(kMaxPsfWidthPx) + "] px");
}

void load_blur(const ParamTable& t, const optics::AiryParams& optics_for_n, optics::DefocusParams& d) {
  const auto px = t.opt_double("defocus_blur_px"), dz = t.opt_double("defocus_um");
  if (px && dz) t.fail("defocus_um", "give either defocus_blur_px or defocus_um, not both");
  if (px) d.blur_diameter_px = *px;
  if (dz)  // blur disc d = |dz| / N (docs/physics.md section 5)
    d.blur_diameter_px = optics::DefocusParams::blur_diameter_px_from_defocus(
        *dz * kUm, optics_for_n.f_number(), optics_for_n.pixel_pitch_m);
  try {
    d.validate();
  } catch (const ParamError& e) {
    t.fail(px ? "defocus_blur_px" : "defocus_um", e.reason());
  }
}

// A PSF table must be buildable in reasonable time and memory (checked
// before it is built): at most kMaxTableEvaluations profile evaluations
// (measured: about 1.6e7 per second, so at most about a minute; a 2000 px
// defocus blur of a 1 px Gaussian core needs 2.6e8).
constexpr double kMaxTableEvaluations = 1e9;
void check_table_cost(const ParamTable& t, const optics::TableCost& c, const std::string& key) {
  if (c.evaluations > kMaxTableEvaluations) {
    std::ostringstream os;
    os << "the PSF profile table would take about " << std::setprecision(2) << c.evaluations
       << " profile evaluations (at most " << kMaxTableEvaluations
       << ", about a minute): reduce it, or coarsen psf.quadrature (order, subdivisions, table_samples_per_scale)";
    t.fail(key, os.str());
  }
  if (const std::string m = memory_excess(c.bytes(), "the PSF profile table"); !m.empty()) t.fail(key, m);
}

optics::QuadratureParams load_quadrature(const ParamTable& t) {
  const ParamTable q = t.sub("quadrature");
  optics::QuadratureParams p;
  p.order = int(q.get_int_in("order", p.order, 1, 64));
  p.subdivisions = int(q.get_int_in("subdivisions", p.subdivisions, 1, 64));
  return p;
}

int table_samples(const ParamTable& t) {  // 0 = the model's default
  return int(t.sub("quadrature").get_int_in("table_samples_per_scale", 0, 0, 4096));
}

PsfSpec load_psf(const ParamTable& t, const Scenario& s, const std::string& base_dir) {
  PsfSpec p;
  const std::string model =
      t.get_choice("model", "gaussian", {"gaussian", "airy", "defocus", "polychromatic", "tabulated"});
  if (model == "gaussian") {
    p.model = PsfModel::Gaussian;
    load_gaussian(t, p.gaussian);
  } else if (model == "airy") {
    p.model = PsfModel::Airy;
    load_airy(t, s, p.airy);
  } else if (model == "defocus") {
    p.model = PsfModel::Defocus;
    const std::string core = t.get_choice("core", "gaussian", {"gaussian", "airy"});
    p.defocus_airy_core = core == "airy";
    if (p.defocus_airy_core || t.has("defocus_um")) load_airy(t, s, p.airy);  // N for defocus_um
    if (!p.defocus_airy_core) {
      load_gaussian(t, p.gaussian);
      if (p.gaussian.sigma_x_px != p.gaussian.sigma_y_px)
        t.fail("sigma_px", "a defocus core must be a circular Gaussian (sigma_px or fwhm_px)");
    }
    load_blur(t, p.airy, p.defocus);
    p.table_samples_per_scale = table_samples(t);
    optics::DefocusNumerics n;
    n.quadrature = load_quadrature(t);
    if (p.table_samples_per_scale > 0) n.table_samples_per_scale = p.table_samples_per_scale;
    check_table_cost(t,
                     p.defocus_airy_core ? optics::DefocusPsf::table_cost(p.defocus, p.airy, n)
                                         : optics::DefocusPsf::table_cost(p.defocus, p.gaussian, n),
                     t.has("defocus_um") ? "defocus_um" : "defocus_blur_px");
  } else if (model == "polychromatic") {
    p.model = PsfModel::Polychromatic;
    load_airy(t, s, p.airy);
    auto& pc = p.polychromatic;
    pc.temperature_K = t.get_double("temperature_K", pc.temperature_K);
    pc.wavelength_min_m = t.get_double("wavelength_min_nm", pc.wavelength_min_m / kNm) * kNm;
    pc.wavelength_max_m = t.get_double("wavelength_max_nm", pc.wavelength_max_m / kNm) * kNm;
    pc.wavelength_samples = int(t.get_int_in("samples", pc.wavelength_samples, 1, 256));
    pc.temperature_K = t.get_double_in("temperature_K", pc.temperature_K, 100.0, 1e6, "K");
    pc.wavelength_min_m = t.get_double_in("wavelength_min_nm", pc.wavelength_min_m / kNm, 50.0, 50000.0, "nm") * kNm;
    pc.wavelength_max_m = t.get_double_in("wavelength_max_nm", pc.wavelength_max_m / kNm, 50.0, 50000.0, "nm") * kNm;
    if (const auto curve = t.opt_pairs("qe_curve"))  // [[wavelength_nm, qe], ...]
      for (const auto& [nm, qe] : *curve) pc.qe_curve.push_back({nm * kNm, qe});
    load_blur(t, p.airy, p.defocus);
    try {
      pc.validate();
    } catch (const ParamError& e) {
      const std::string k = e.key();
      t.fail(k == "wavelength_samples" ? "samples"
             : k == "wavelength_min_m" ? "wavelength_min_nm"
             : k == "wavelength_max_m" ? "wavelength_max_nm"
                                       : k,
             e.reason());
    }
    p.table_samples_per_scale = table_samples(t);
    optics::PolychromaticNumerics n;
    n.quadrature = load_quadrature(t);
    if (p.table_samples_per_scale > 0) n.table_samples_per_scale = p.table_samples_per_scale;
    try {
      check_table_cost(t,
                       optics::PolychromaticPsf::table_cost(pc, p.airy, n,
                                                            p.defocus.blur_diameter_px > 0 ? &p.defocus : nullptr),
                       p.defocus.blur_diameter_px > 0 ? (t.has("defocus_um") ? "defocus_um" : "defocus_blur_px")
                                                      : "samples");
    } catch (const ParamError& e) {
      t.fail(e.key(), e.reason());
    }
  } else {
    p.model = PsfModel::Tabulated;
    const auto file = t.opt_string("file");
    if (!file) t.fail("file", "a tabulated PSF needs file = \"psf.exr\" (EXR, FITS, PNG or TIFF)");
    std::filesystem::path path(*file);
    if (path.is_relative()) path = std::filesystem::path(base_dir) / path;
    p.table_file = path.string();
    ImageF img;
    try {
      img = io::read_frame(path);
    } catch (const InputError& e) {
      t.fail("file", e.what());
    }
    if (img.width() > 8192 || img.height() > 8192)
      t.fail("file", path.string() + " is " + std::to_string(img.width()) + " x " + std::to_string(img.height()) +
                         " samples; a PSF table may have at most 8192 x 8192");
    auto table = std::make_shared<ImageD>(convert<double>(img));
    table->set_origin(0, 0);
    p.table = table;
    p.tabulated.sample_px = t.get_double_in("sample_px", p.tabulated.sample_px, 1e-3, 1000.0, "px");
    validate_in([&] { p.tabulated.validate(); }, t);
    try {
      optics::TabulatedPsf check(*p.table, p.tabulated);
    } catch (const ParamError& e) {
      t.fail("file", e.reason());
    }
  }

  p.quadrature = load_quadrature(t);
  p.table_samples_per_scale = table_samples(t);

  if (t.has_table("field")) {
    const ParamTable f = t.sub("field");
    auto& fp = p.field;
    fp.base_sigma_px = p.model == PsfModel::Gaussian ? p.gaussian.sigma_x_px : 1.0;  // others: their own width
    fp.curvature_px_per_deg2 = f.get_double("curvature_px_per_deg2", fp.curvature_px_per_deg2);
    fp.astigmatism_px_per_deg2 = f.get_double("astigmatism_px_per_deg2", fp.astigmatism_px_per_deg2);
    fp.coma_px_per_deg = f.get_double("coma_px_per_deg", fp.coma_px_per_deg);
    fp.coma_fraction = f.get_double("coma_fraction", fp.coma_fraction);
    fp.coma_sigma_factor = f.get_double("coma_sigma_factor", fp.coma_sigma_factor);
    validate_in([&] { fp.validate(); }, f);
    p.field_dependent = true;
  }
  return p;
}

// ---- [detector] -------------------------------------------------------------------
void load_detector(const ParamTable& t, detector::DetectorParams& d) {
  auto& r = d.response;
  r.fill_x = t.get_double("fill_x", r.fill_x);
  r.fill_y = t.get_double("fill_y", r.fill_y);
  if (const auto pl = t.opt_string("placement")) {
    try {
      r.placement = detector::parse_fill_placement(*pl);
    } catch (const ParamError& e) {
      t.fail("placement", e.reason());
    }
  }
  r.offset_x_px = t.get_double("offset_x_px", r.offset_x_px);
  r.offset_y_px = t.get_double("offset_y_px", r.offset_y_px);
  r.prnu_rms = t.get_double("prnu_rms", r.prnu_rms);
  auto& k = d.dark;
  k.dark_current_e_per_s = t.get_double("dark_current_e_per_s", k.dark_current_e_per_s);
  k.dsnu_e_per_s = t.get_double("dsnu_e_per_s", k.dsnu_e_per_s);
  k.hot_pixel_fraction = t.get_double("hot_pixel_fraction", k.hot_pixel_fraction);
  k.hot_pixel_rate_e_per_s = t.get_double("hot_pixel_rate_e_per_s", k.hot_pixel_rate_e_per_s);
  k.temperature_K = t.opt_double("temperature_K");
  k.reference_temperature_K = t.get_double("reference_temperature_K", k.reference_temperature_K);
  k.doubling_K = t.get_double("doubling_K", k.doubling_K);
  auto& n = d.noise;
  n.background_e_per_px_s = t.get_double("background_e_per_px_s", n.background_e_per_px_s);
  n.shot_noise = t.get_bool("shot_noise", n.shot_noise);
  n.read_noise_e = t.get_double("read_noise_e", n.read_noise_e);
  d.full_well.full_well_e = t.get_double("full_well_e", d.full_well.full_well_e);
  d.full_well.blooming = t.get_bool("blooming", d.full_well.blooming);
  d.adc.gain_e_per_dn = t.get_double("gain_e_per_dn", d.adc.gain_e_per_dn);
  d.adc.bias_dn = t.get_double("bias_dn", d.adc.bias_dn);
  d.adc.adc_bits = int(t.get_int_in("adc_bits", d.adc.adc_bits, 1, 16));
  validate_in([&] { d.validate(); }, t);
  // Electron counts and rates beyond kMaxElectrons are refused as absurd (they
  // would overflow the noise samplers' exact arithmetic).
  for (const char* k : {"background_e_per_px_s", "dark_current_e_per_s", "dsnu_e_per_s", "hot_pixel_rate_e_per_s",
                        "read_noise_e", "full_well_e"})
    if (const auto v = t.opt_double(k); v && *v > kMaxElectrons)
      t.fail(k, "must be at most " + num(kMaxElectrons) + " e-, got " + num(*v));
  if (const auto g = t.opt_double("gain_e_per_dn"); g && (*g < 1e-6 || *g > 1e9))
    t.fail("gain_e_per_dn", "must be in [1e-06, 1e+09] e-/DN, got " + num(*g));
  if (const auto b = t.opt_double("bias_dn"); b && *b > 65535)
    t.fail("bias_dn", "must be at most 65535 DN (the 16-bit ADC range), got " + num(*b));
}

StarSpec load_star(const ParamTable& t, std::int64_t id, const Scenario& s, const optics::Camera& cam,
                   const std::string& base_dir) {
  StarSpec st;
  st.where = t.where();
  st.id = t.get_int_in("id", id, 0, 9007199254740992LL);  // 2^53: exact in JSON readers
  st.x_px = t.opt_double_in("x_px", -kMaxPositionPx, kMaxPositionPx, "px");
  st.y_px = t.opt_double_in("y_px", -kMaxPositionPx, kMaxPositionPx, "px");
  st.field_x_deg = t.opt_double("field_x_deg");
  st.field_y_deg = t.opt_double("field_y_deg");
  const bool pix = st.x_px || st.y_px, field = st.field_x_deg || st.field_y_deg;
  if (pix && field) t.fail("field_x_deg", "give the position as x_px/y_px or as field_x_deg/field_y_deg, not both");
  if (!pix && !field) t.fail("x_px", "a star needs x_px and y_px, or field_x_deg and field_y_deg");
  if (pix && !(st.x_px && st.y_px)) t.fail(st.x_px ? "y_px" : "x_px", "x_px and y_px go together");
  if (field && !(st.field_x_deg && st.field_y_deg))
    t.fail(st.field_x_deg ? "field_y_deg" : "field_x_deg", "field_x_deg and field_y_deg go together");
  if (field) {
    for (const char* k : {"field_x_deg", "field_y_deg"})
      if (std::abs(*t.opt_double(k)) >= 89.0) t.fail(k, "field angles must be within +-89 deg");
    const optics::PixelPosition p = cam.project(*st.field_x_deg, *st.field_y_deg);
    if (!(std::abs(p.x_px) <= kMaxPositionPx && std::abs(p.y_px) <= kMaxPositionPx))
      t.fail("field_x_deg", "projects to pixel (" + num(p.x_px) + ", " + num(p.y_px) + "), more than " +
                                num(kMaxPositionPx) + " px from the frame");
  }
  st.magnitude = t.opt_double_in("magnitude", -30.0, 40.0, "mag");
  st.electrons = t.opt_double_in("electrons", 0.0, kMaxElectrons, "e-");
  if (st.magnitude && st.electrons) t.fail("electrons", "give magnitude or electrons, not both");
  if (!st.magnitude && !st.electrons) t.fail("magnitude", "a star needs magnitude or electrons");
  if (st.magnitude) {
    const double e = optics::Photometry(s.photometry).electrons(*st.magnitude, s.exposure_s);
    if (!(e <= kMaxElectrons))
      t.fail("magnitude", "gives " + num(e) + " e- per exposure, more than " + num(kMaxElectrons));
  }
  if (t.has_table("psf")) st.psf = load_psf(t.sub("psf"), s, base_dir);
  return st;
}

}  // namespace

const std::vector<std::string>& all_sections() {
  static const std::vector<std::string> s{"scene",     "camera", "photometry", "psf",          "detector", "render",
                                          "output",    "star",   "microstep",  "centroid",     "compensation",
                                          "report",    "sweep",  "regress",    "fieldgrid",    "sky",      "attitude",
                                          "motion",    "starmap", "montecarlo", "calibrate"};
  return s;
}

Document make_document(const std::string& text, const std::string& file_name, const std::vector<Override>& overrides,
                       const std::string& base_dir) {
  Document d;
  d.root = parse_toml(text, file_name);
  d.sensor_sections = merge_sensor(d.root, d.origins, file_name, base_dir, overrides);
  apply_overrides(d.root, overrides, d.origins);
  if (d.root.contains("sensor")) {
    const std::string name = d.root["sensor"].value_or(std::string());
    d.text = to_toml_text(d.root, overrides.empty() ? "the scenario with its sensor (" + name + ") merged in"
                                                    : "the scenario with its sensor (" + name +
                                                          ") merged in and the command line's overrides applied");
  } else {
    d.text = overrides.empty() ? text : to_toml_text(d.root);
  }
  return d;
}

void load_output_settings(const ParamTable& o, OutputSettings& out) {
  if (const auto f = o.opt_strings("formats")) {
    if (f->empty()) o.fail("formats", "list at least one of " + io::frame_writer_names());
    std::set<std::string> seen;
    for (const auto& x : *f) {
      if (!io::find_frame_writer(x)) o.fail("formats", "'" + x + "' is not one of " + io::frame_writer_names());
      if (!seen.insert(x).second) o.fail("formats", "'" + x + "' is listed twice");
    }
    out.formats = *f;
  }
  out.electrons_channel = o.get_bool("electrons_channel", out.electrons_channel);
}

// The render driver holds the full frame: expected electrons (double), the
// fixed patterns (2 float), the noise-free electrons channel (double, then
// float), the DN frame (float) and a writer's buffer (<= 8 bytes).
void check_frame_memory(const Scenario& s) {
  check_memory(kRenderBytesPerPixel * double(s.detector.sensor.width_px) * double(s.detector.sensor.height_px),
               s.frame_where,
               "a " + std::to_string(s.detector.sensor.width_px) + " x " + std::to_string(s.detector.sensor.height_px) +
                   " px frame");
}

Scenario parse_scenario(const std::string& text, const std::string& file_name, const std::string& base_dir,
                        const std::vector<Override>& overrides) {
  const Document doc = make_document(text, file_name, overrides, base_dir);
  const ParamTable t(doc, file_name);
  t.set_driver("starsim render", all_sections());
  Scenario s = parse_scenario_tables(t, doc.text, file_name, base_dir);

  const ParamTable sc = t.sub("scene");
  s.frames = int(sc.get_int_in("frames", s.frames, 1, 1000000));

  load_output_settings(t.sub("output"), s.output);

  const optics::Camera cam = s.camera_model();
  std::set<std::int64_t> ids;
  const auto stars = t.tables("star");
  for (std::size_t i = 0; i < stars.size(); ++i) {
    s.stars.push_back(load_star(stars[i], std::int64_t(i), s, cam, base_dir));
    if (!ids.insert(s.stars.back().id).second)
      stars[i].fail("id", "star id " + std::to_string(s.stars.back().id) +
                              " is used twice (ids default to the star's index in the file)");
  }
  t.check_unused();
  return s;  // the render driver checks the frame's memory (check_frame_memory) once it knows its formats
}

Scenario parse_scenario_tables(const ParamTable& t, const std::string& text, const std::string& file_name,
                               const std::string& base_dir) {
  Scenario s;
  s.file = file_name;
  s.text = text;
  if (t.opt_string("sensor")) s.sensor = describe_sensor(t.table(), t.where("sensor"), base_dir);
  if (t.opt_strings("sensor_unset") && s.sensor.name.empty())  // applied by make_document (sensor.h)
    t.fail("sensor_unset", "removes keys of the sensor the scenario names: there is no `sensor` key");
  s.frame_where = t.sub("camera").where("width_px") + ": key 'camera.width_px'";

  const ParamTable sc = t.sub("scene");
  s.exposure_s = sc.get_double_in("exposure_s", s.exposure_s, 0.0, 1e6, "s");
  s.seed = std::uint64_t(sc.get_int_in("seed", (long long)s.seed, 0, std::numeric_limits<long long>::max()));

  s.camera = load_camera(t.sub("camera"), s.detector.sensor);
  s.photometry = load_photometry(t.sub("photometry"));
  s.psf = load_psf(t.sub("psf"), s, base_dir);
  load_detector(t.sub("detector"), s.detector);

  const ParamTable r = t.sub("render");
  s.render.flux_eps = r.get_double("flux_eps", s.render.flux_eps);
  if (!(s.render.flux_eps > 0 && s.render.flux_eps < 0.1)) r.fail("flux_eps", "must be in (0, 0.1)");
  s.render.max_radius_px = int(r.get_int_in("max_radius_px", s.render.max_radius_px, 1, 4096));
  s.render.smear_step_px = r.get_double_in("smear_step_px", s.render.smear_step_px, 0.01, 10.0, "px");
  return s;
}

std::string read_scenario_text(const std::string& path) {
  std::string text = read_text_file(path, kMaxScenarioBytes, "scenario");
  note_input(path);
  return text;
}

Scenario load_scenario(const std::string& path, const std::vector<Override>& overrides) {
  const std::filesystem::path p(path);
  return parse_scenario(read_scenario_text(path), path, p.has_parent_path() ? p.parent_path().string() : ".",
                        overrides);
}

}  // namespace starsim::scene
