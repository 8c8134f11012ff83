#include "starsim/scene/scenario.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "starsim/core/error.h"
#include "starsim/io/frames.h"
#include "starsim/scene/param_table.h"

namespace starsim::scene {

namespace {

constexpr double kMm = 1e-3, kUm = 1e-6, kNm = 1e-9;

// Runs a Params::validate() and turns its ParamError into a file/line error
// about the same key in table t.
template <class P>
void validate_in(const P& p, const ParamTable& t) {
  try {
    p.validate();
  } catch (const ParamError& e) {
    t.fail(e.key(), e.reason());
  }
}

double positive(const ParamTable& t, const std::string& key, double v) {
  if (!(v > 0)) t.fail(key, "must be > 0, got " + std::to_string(v));
  return v;
}

// ---- [camera] -------------------------------------------------------------
optics::CameraParams load_camera(const ParamTable& t) {
  optics::CameraParams c;
  const long long w = t.get_int("width_px", c.width_px), h = t.get_int("height_px", c.height_px);
  if (w < 1 || w > 65536) t.fail("width_px", "must be in 1..65536, got " + std::to_string(w));
  if (h < 1 || h > 65536) t.fail("height_px", "must be in 1..65536, got " + std::to_string(h));
  c.width_px = int(w);
  c.height_px = int(h);
  if (const auto pitch = t.opt_double("pixel_pitch_um")) c.pixel_pitch_m = positive(t, "pixel_pitch_um", *pitch) * kUm;
  const auto f = t.opt_double("focal_length_mm");
  const auto fov = t.opt_double("fov_x_deg");
  if (f && fov) t.fail("fov_x_deg", "give either focal_length_mm or fov_x_deg, not both");
  if (!f && !fov) t.fail("focal_length_mm", "the camera needs focal_length_mm (with pixel_pitch_um) or fov_x_deg");
  if (f) {
    c.focal_length_m = positive(t, "focal_length_mm", *f) * kMm;
    if (!c.pixel_pitch_m) t.fail("focal_length_mm", "focal_length_mm needs pixel_pitch_um");
  }
  if (fov) c.fov_x_deg = *fov;
  c.principal_x_px = t.opt_double("principal_x_px");
  c.principal_y_px = t.opt_double("principal_y_px");
  c.k1 = t.get_double("k1", 0.0);
  c.k2 = t.get_double("k2", 0.0);
  validate_in(c, t);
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
  validate_in(p, t);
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
  try {
    g.validate();
  } catch (const ParamError& e) {  // report against the key the user wrote
    std::string key = e.key();
    if (sigma) key = "sigma_px";
    else if (fwhm) key = "fwhm_px";
    else if (fx && key != "angle_deg") key = key == "sigma_x_px" ? "fwhm_x_px" : "fwhm_y_px";
    t.fail(key, e.reason());
  }
}

void load_airy(const ParamTable& t, const Scenario& s, optics::AiryParams& a) {
  a.wavelength_m = t.get_double("wavelength_nm", 550.0) * kNm;
  a.aperture_m = t.get_double("aperture_mm", s.photometry.aperture_m / kMm) * kMm;
  a.obscuration = t.get_double("obscuration", 0.0);
  if (!s.camera.pixel_pitch_m)
    t.fail("model", "diffraction PSFs need the pixel size: set camera.pixel_pitch_um");
  a.pixel_pitch_m = *s.camera.pixel_pitch_m;
  a.focal_length_m = optics::Camera(s.camera).focal_length_px() * a.pixel_pitch_m;
  validate_in(a, t);
}

void load_blur(const ParamTable& t, const optics::AiryParams& optics_for_n, optics::DefocusParams& d) {
  const auto px = t.opt_double("defocus_blur_px"), dz = t.opt_double("defocus_um");
  if (px && dz) t.fail("defocus_um", "give either defocus_blur_px or defocus_um, not both");
  if (px) d.blur_diameter_px = *px;
  if (dz)  // blur disc d = |dz| / N (physics.md section 6)
    d.blur_diameter_px = optics::DefocusParams::blur_diameter_px_from_defocus(
        *dz * kUm, optics_for_n.f_number(), optics_for_n.pixel_pitch_m);
  try {
    d.validate();
  } catch (const ParamError& e) {
    t.fail(px ? "defocus_blur_px" : "defocus_um", e.reason());
  }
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
  } else if (model == "polychromatic") {
    p.model = PsfModel::Polychromatic;
    load_airy(t, s, p.airy);
    auto& pc = p.polychromatic;
    pc.temperature_K = t.get_double("temperature_K", pc.temperature_K);
    pc.wavelength_min_m = t.get_double("wavelength_min_nm", pc.wavelength_min_m / kNm) * kNm;
    pc.wavelength_max_m = t.get_double("wavelength_max_nm", pc.wavelength_max_m / kNm) * kNm;
    pc.wavelength_samples = int(t.get_int("samples", pc.wavelength_samples));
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
    auto table = std::make_shared<ImageD>(convert<double>(img));
    table->set_origin(0, 0);
    p.table = table;
    p.tabulated.sample_px = t.get_double("sample_px", p.tabulated.sample_px);
    validate_in(p.tabulated, t);
    try {
      optics::TabulatedPsf check(*p.table, p.tabulated);
    } catch (const ParamError& e) {
      t.fail("file", e.reason());
    }
  }

  const ParamTable q = t.sub("quadrature");
  p.quadrature.order = int(q.get_int("order", p.quadrature.order));
  p.quadrature.subdivisions = int(q.get_int("subdivisions", p.quadrature.subdivisions));
  if (p.quadrature.order < 1 || p.quadrature.order > 64) q.fail("order", "must be in 1..64");
  if (p.quadrature.subdivisions < 1 || p.quadrature.subdivisions > 64) q.fail("subdivisions", "must be in 1..64");
  p.table_samples_per_scale = int(q.get_int("table_samples_per_scale", 0));
  if (p.table_samples_per_scale < 0 || p.table_samples_per_scale > 4096)
    q.fail("table_samples_per_scale", "must be in 0..4096 (0 = model default)");

  if (t.has_table("field")) {
    if (p.model != PsfModel::Gaussian || p.gaussian.sigma_x_px != p.gaussian.sigma_y_px)
      t.fail("field", "field dependence is modelled for a circular gaussian PSF (sigma_px or fwhm_px)");
    const ParamTable f = t.sub("field");
    auto& fp = p.field;
    fp.base_sigma_px = p.gaussian.sigma_x_px;
    fp.curvature_px_per_deg2 = f.get_double("curvature_px_per_deg2", fp.curvature_px_per_deg2);
    fp.astigmatism_px_per_deg2 = f.get_double("astigmatism_px_per_deg2", fp.astigmatism_px_per_deg2);
    fp.coma_px_per_deg = f.get_double("coma_px_per_deg", fp.coma_px_per_deg);
    fp.coma_fraction = f.get_double("coma_fraction", fp.coma_fraction);
    fp.coma_sigma_factor = f.get_double("coma_sigma_factor", fp.coma_sigma_factor);
    validate_in(fp, f);
    p.field_dependent = true;
  }
  return p;
}

// ---- [detector] -------------------------------------------------------------------
detector::DetectorParams load_detector(const ParamTable& t, const optics::CameraParams& cam) {
  detector::DetectorParams d;
  d.sensor.width_px = cam.width_px;
  d.sensor.height_px = cam.height_px;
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
  const long long bits = t.get_int("adc_bits", d.adc.adc_bits);
  if (bits < 1 || bits > 16) t.fail("adc_bits", "must be in 1..16, got " + std::to_string(bits));
  d.adc.adc_bits = int(bits);
  validate_in(d, t);
  return d;
}

StarSpec load_star(const ParamTable& t, int id, const Scenario& s, const std::string& base_dir) {
  StarSpec st;
  st.id = int(t.get_int("id", id));
  st.x_px = t.opt_double("x_px");
  st.y_px = t.opt_double("y_px");
  st.field_x_deg = t.opt_double("field_x_deg");
  st.field_y_deg = t.opt_double("field_y_deg");
  const bool pix = st.x_px || st.y_px, field = st.field_x_deg || st.field_y_deg;
  if (pix && field) t.fail("field_x_deg", "give the position as x_px/y_px or as field_x_deg/field_y_deg, not both");
  if (!pix && !field) t.fail("x_px", "a star needs x_px and y_px, or field_x_deg and field_y_deg");
  if (pix && !(st.x_px && st.y_px)) t.fail(st.x_px ? "y_px" : "x_px", "x_px and y_px go together");
  if (field && !(st.field_x_deg && st.field_y_deg))
    t.fail(st.field_x_deg ? "field_y_deg" : "field_x_deg", "field_x_deg and field_y_deg go together");
  if (field && (std::abs(*st.field_x_deg) >= 89.0 || std::abs(*st.field_y_deg) >= 89.0))
    t.fail("field_x_deg", "field angles must be within +-89 deg");
  st.magnitude = t.opt_double("magnitude");
  st.electrons = t.opt_double("electrons");
  if (st.magnitude && st.electrons) t.fail("electrons", "give magnitude or electrons, not both");
  if (!st.magnitude && !st.electrons) t.fail("magnitude", "a star needs magnitude or electrons");
  if (st.electrons && !(*st.electrons >= 0)) t.fail("electrons", "must be >= 0");
  if (st.magnitude && (*st.magnitude < -30 || *st.magnitude > 40)) t.fail("magnitude", "must be in -30..40");
  if (t.has_table("psf")) st.psf = load_psf(t.sub("psf"), s, base_dir);
  return st;
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& file_name, const std::string& base_dir) {
  const toml::table root = parse_toml(text, file_name);
  const ParamTable t(root, file_name);
  Scenario s = parse_scenario_tables(t, text, file_name, base_dir);
  t.check_unused();
  return s;
}

Scenario parse_scenario_tables(const ParamTable& t, const std::string& text, const std::string& file_name,
                               const std::string& base_dir) {
  Scenario s;
  s.file = file_name;
  s.text = text;

  const ParamTable sc = t.sub("scene");
  s.exposure_s = sc.get_double("exposure_s", s.exposure_s);
  if (!(s.exposure_s >= 0) || s.exposure_s > 1e6) sc.fail("exposure_s", "must be in [0, 1e6] s");
  const long long frames = sc.get_int("frames", s.frames);
  if (frames < 1 || frames > 1000000) sc.fail("frames", "must be in 1..1000000");
  s.frames = int(frames);
  const long long seed = sc.get_int("seed", (long long)s.seed);
  if (seed < 0) sc.fail("seed", "must be >= 0");
  s.seed = std::uint64_t(seed);

  s.camera = load_camera(t.sub("camera"));
  s.photometry = load_photometry(t.sub("photometry"));
  s.psf = load_psf(t.sub("psf"), s, base_dir);
  s.detector = load_detector(t.sub("detector"), s.camera);

  const ParamTable r = t.sub("render");
  s.render.flux_eps = r.get_double("flux_eps", s.render.flux_eps);
  if (!(s.render.flux_eps > 0 && s.render.flux_eps < 0.1)) r.fail("flux_eps", "must be in (0, 0.1)");
  const long long maxr = r.get_int("max_radius_px", s.render.max_radius_px);
  if (maxr < 1 || maxr > 4096) r.fail("max_radius_px", "must be in 1..4096");
  s.render.max_radius_px = int(maxr);

  const ParamTable o = t.sub("output");
  if (const auto f = o.opt_strings("formats")) {
    for (const auto& x : *f)
      if (x != "exr" && x != "png" && x != "fits") o.fail("formats", "'" + x + "' is not one of exr, png, fits");
    s.output.formats = *f;
  }
  s.output.electrons_channel = o.get_bool("electrons_channel", s.output.electrons_channel);

  int id = 0;
  for (const ParamTable& st : t.tables("star")) s.stars.push_back(load_star(st, id++, s, base_dir));

  // A frame must fit in memory: the renderer holds about 24 bytes per pixel
  // (double expected electrons, double mean, float DN and format buffers).
  const double bytes = 24.0 * double(s.camera.width_px) * double(s.camera.height_px);
  const double phys = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
  if (phys > 0 && bytes > 0.5 * phys) {
    std::ostringstream os;
    os << "frame " << s.camera.width_px << " x " << s.camera.height_px << " needs about "
       << bytes / 1e9 << " GB, more than half of this machine's memory (" << phys / 1e9 << " GB)";
    t.sub("camera").fail("width_px", os.str());
  }
  return s;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open scenario file");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::filesystem::path p(path);
  return parse_scenario(ss.str(), path, p.has_parent_path() ? p.parent_path().string() : ".");
}

}  // namespace starsim::scene
