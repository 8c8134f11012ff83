// Scenario loading: every key reaches its model, and bad input gives one-line
// errors naming file, line, key and reason.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <string>

#include "../scratch.h"
#include "starsim/core/error.h"
#include "starsim/scene/scenario.h"

using namespace starsim;
using Catch::Matchers::Contains;

namespace {

const std::string kBase = R"([camera]
width_px = 64
height_px = 48
fov_x_deg = 5
pixel_pitch_um = 5.5
)";

// The message a render driver gives: parsing, then the frame-size check it makes before rendering.
std::string error_of(const std::string& text) {
  try {
    scene::check_frame_memory(scene::parse_scenario(text, "bad.toml"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("The embedded default scenario loads and has stars of several PSF models", "[scenario]") {
  const auto s = scene::default_scenario();
  CHECK(s.stars.size() >= 5);
  CHECK(s.detector.adc.adc_bits == 12);
  int overrides = 0;
  for (const auto& st : s.stars) overrides += st.psf.has_value();
  CHECK(overrides >= 4);
  CHECK(s.text == scene::default_scenario_text());
}

TEST_CASE("Scenario keys are converted to SI and pixel units once at load", "[scenario]") {
  const auto s = scene::parse_scenario(R"([scene]
exposure_s = 0.25
frames = 3
seed = 5
[camera]
width_px = 100
height_px = 80
focal_length_mm = 50
pixel_pitch_um = 5
[photometry]
aperture_mm = 20
[psf]
model = "defocus"
core = "airy"
wavelength_nm = 700
defocus_um = 25
[detector]
fill_x = 0.8
placement = "insensitive_left"
adc_bits = 8
gain_e_per_dn = 2
[[star]]
x_px = 10
y_px = 20
electrons = 1000
)", "ok.toml");
  CHECK(s.exposure_s == 0.25);
  CHECK(s.frames == 3);
  CHECK(s.seed == 5);
  CHECK(*s.camera.focal_length_m == Approx(0.05));
  CHECK(*s.camera.pixel_pitch_m == Approx(5e-6));
  CHECK(s.photometry.aperture_m == Approx(0.02));
  CHECK(s.psf.model == scene::PsfModel::Defocus);
  CHECK(s.psf.defocus_airy_core);
  CHECK(s.psf.airy.wavelength_m == Approx(700e-9));
  // blur disc d = dz / N = 25 um / (50/20) = 10 um = 2 px
  CHECK(s.psf.defocus.blur_diameter_px == Approx(2.0));
  CHECK(s.detector.response.fill_x == 0.8);
  CHECK(s.detector.adc.adc_bits == 8);
  CHECK(s.detector.sensor.width_px == 100);
}

TEST_CASE("Malformed TOML is reported with file and line", "[scenario][bad-input]") {
  CHECK_THAT(error_of("[scene]\nframes = [1,\n"), Contains("bad.toml:") && Contains("malformed TOML"));
}

TEST_CASE("An unknown or misspelt key is reported with its line and the nearest known key",
          "[scenario][bad-input]") {
  const std::string e = error_of(kBase + "[psf]\nsigmaa_px = 1.0\n");
  CHECK_THAT(e, Contains("bad.toml:7") && Contains("'psf.sigmaa_px'") && Contains("unknown key") &&
                    Contains("did you mean 'sigma_px'"));
  CHECK_THAT(error_of(kBase + "[detectr]\nadc_bits = 8\n"),
             Contains("section [detectr]") && Contains("unknown section") && Contains("did you mean [detector]"));
  CHECK_THAT(error_of(kBase + "[[star]]\nx_px = 1\ny_px = 2\nelectrons = 5\nmagnitdue = 3\n"),
             Contains("'star[0].magnitdue'") && Contains("did you mean 'magnitude'"));
}

TEST_CASE("A value of the wrong type names the key and the types", "[scenario][bad-input]") {
  CHECK_THAT(error_of(kBase + "[psf]\nsigma_px = \"wide\"\n"),
             Contains("bad.toml:7") && Contains("'psf.sigma_px'") && Contains("expected a number, got a string"));
  CHECK_THAT(error_of(kBase + "[detector]\nadc_bits = 8.5\n"), Contains("'detector.adc_bits'") && Contains("integer"));
}

TEST_CASE("Out-of-range values are rejected with the key and the reason", "[scenario][bad-input]") {
  CHECK_THAT(error_of(kBase + "[psf]\nsigma_px = -1.0\n"), Contains("bad.toml:7") && Contains("'psf.sigma_px'"));
  CHECK_THAT(error_of(kBase + "[detector]\nfill_x = 1.5\n"), Contains("'detector.fill_x'"));
  CHECK_THAT(error_of(kBase + "[detector]\nfill_y = 0\n"), Contains("'detector.fill_y'"));
  CHECK_THAT(error_of(kBase + "[detector]\nadc_bits = 17\n"), Contains("'detector.adc_bits'") && Contains("1..16"));
  CHECK_THAT(error_of(kBase + "[detector]\nadc_bits = 0\n"), Contains("'detector.adc_bits'"));
  CHECK_THAT(error_of(kBase + "[detector]\nread_noise_e = -2\n"), Contains("'detector.read_noise_e'"));
  CHECK_THAT(error_of(kBase + "[scene]\nframes = 0\n"), Contains("'scene.frames'"));
  CHECK_THAT(error_of(kBase + "[psf]\nmodel = \"lorentz\"\n"), Contains("'psf.model'") && Contains("gaussian"));
  CHECK_THAT(error_of(kBase + "[[star]]\nx_px = 3\nelectrons = 1\n"), Contains("'star[0].") && Contains("y_px"));
}

TEST_CASE("A frame too large for this machine's memory is rejected before anything is allocated",
          "[scenario][bad-input]") {
  CHECK_THAT(error_of("[camera]\nwidth_px = 65536\nheight_px = 65536\nfov_x_deg = 10\n"),
             Contains("'camera.width_px'") && Contains("GB"));
  CHECK_THAT(error_of("[camera]\nwidth_px = 100000\nheight_px = 10\nfov_x_deg = 10\n"),
             Contains("'camera.width_px'") && Contains("1..65536"));
}

TEST_CASE("A missing scenario or PSF file is reported with its path", "[scenario][bad-input]") {
  CHECK_THROWS_WITH(scene::load_scenario("/nonexistent/s.toml"),
                    Contains("/nonexistent/s.toml") && Contains("does not exist"));
  CHECK_THAT(error_of(kBase + "[psf]\nmodel = \"tabulated\"\nfile = \"/nonexistent/psf.fits\"\n"),
             Contains("'psf.file'") && Contains("/nonexistent/psf.fits"));
}

#include <filesystem>
#include <iterator>

#include "starsim/io/fits.h"
#include "starsim/render/scene.h"

TEST_CASE("A tabulated PSF is read from a FITS file next to the scenario and keeps unit flux",
          "[scenario][psf]") {
  namespace fs = std::filesystem;
  const fs::path dir = starsim::test::scratch_root("sim") / "tabulated";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // An asymmetric PSF sampled at 0.5 px: a Gaussian blob plus a side lobe.
  ImageF table(21, 21, 0.0f);
  for (int y = 0; y < 21; ++y)
    for (int x = 0; x < 21; ++x)
      table(x, y) = float(std::exp(-((x - 10) * (x - 10) + (y - 10) * (y - 10)) / 8.0) +
                          0.3 * std::exp(-((x - 14) * (x - 14) + (y - 10) * (y - 10)) / 4.0));
  io::FrameMeta m;  // float FITS
  io::write_fits(dir / "psf.fits", table, m);
  const std::string text = kBase + R"([psf]
model = "tabulated"
file = "psf.fits"
sample_px = 0.5
[[star]]
x_px = 30.2
y_px = 20.7
electrons = 1000
)";
  std::ofstream(dir / "s.toml") << text;
  const auto s = scene::load_scenario((dir / "s.toml").string());
  REQUIRE(s.psf.model == scene::PsfModel::Tabulated);
  const render::Scene sc(s);
  const ImageD e = sc.expected_electrons(sc.frame());
  double sum = 0, sx = 0;
  for (int y = 0; y < e.height(); ++y)
    for (int x = 0; x < e.width(); ++x) sum += e(x, y), sx += e(x, y) * x;
  CHECK(sum == Approx(1000).epsilon(1e-9));
  // The light centroid of the PSF is the star's position; pixel sampling of a
  // PSF about 3 px wide shifts the centre of gravity by well under 0.01 px.
  CHECK(sx / sum == Approx(30.2).margin(0.01));
}

TEST_CASE("Every render scenario shipped in scenarios/ loads without error", "[scenario]") {
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(STARSIM_SOURCE_DIR) / "scenarios")) {
    // Micro-step scenarios, sweep files, regression studies, baselines and star
    // maps and calibrations are loaded by their own tests (test_experiments,
    // sweep_checks.py, test_regress, test_starmap, test_calibrate).
    if (e.path().extension() != ".toml") continue;
    if (e.path().parent_path().filename() == "sensors") continue;  // sensors, not scenarios: test_sensor
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bool other = false;
    for (const char* section : {"[microstep]", "[sweep]", "[regress]", "[baseline]", "[sky]", "[attitude]", "[calibrate]"})
      other = other || text.find(std::string("\n") + section) != std::string::npos || text.rfind(section, 0) == 0;
    if (other) continue;
    INFO(e.path());
    CHECK_NOTHROW(render::Scene(scene::load_scenario(e.path().string())));
    ++n;
  }
  CHECK(n >= 2);
}

TEST_CASE("A tabulated PSF table of more than 8192 samples per side is refused, naming the file", "[scenario][psf]") {
  namespace fs = std::filesystem;
  const fs::path dir = starsim::test::scratch_root("sim") / "tabulated_big";
  fs::remove_all(dir);
  fs::create_directories(dir);
  ImageF table(8193, 2, 1.0f);
  io::write_fits(dir / "wide.fits", table, io::FrameMeta{});
  std::ofstream(dir / "s.toml") << kBase + "[psf]\nmodel = \"tabulated\"\nfile = \"wide.fits\"\n";
  CHECK_THROWS_WITH(scene::load_scenario((dir / "s.toml").string()),
                    Contains("'psf.file'") && Contains("wide.fits") && Contains("8192 x 8192"));
}

namespace {
std::string override_error(const std::string& text, const std::vector<std::string>& sets) {
  std::vector<scene::Override> o;
  try {
    for (const auto& s : sets) o.push_back(scene::parse_override(s));
    scene::parse_scenario(text, "s.toml", ".", o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
scene::Scenario with(const std::string& text, const std::vector<std::string>& sets) {
  std::vector<scene::Override> o;
  for (const auto& s : sets) o.push_back(scene::parse_override(s));
  return scene::parse_scenario(text, "s.toml", ".", o);
}
const std::string kStars = kBase + "[psf]\nsigma_px = 0.8\n[[star]]\nid = 5\nx_px = 10\ny_px = 10\nelectrons = 100\n"
                                   "[[star]]\nid = 9\nx_px = 20\ny_px = 20\nelectrons = 200\n";
}  // namespace

TEST_CASE("Overrides (--set) change any key, with array selectors by index and by value, a later one winning",
          "[scenario][overrides]") {
  const auto s = with(kStars, {"psf.sigma_px=1.25", "star[1].electrons=5e4", "star[id=5].x_px=12.5",
                               "psf.quadrature.order=4", "detector.read_noise_e=3", "detector.read_noise_e=7",
                               "psf.model=gaussian"});
  CHECK(s.psf.gaussian.sigma_x_px == 1.25);
  CHECK(*s.stars[1].electrons == 5e4);
  CHECK(*s.stars[0].x_px == 12.5);
  CHECK(s.psf.quadrature.order == 4);              // a table the file does not have is created
  CHECK(s.detector.noise.read_noise_e == 7.0);     // the later override wins
  CHECK(s.psf.model == scene::PsfModel::Gaussian); // a bare word is a string
  // The run records the effective document, which loads to the same scenario.
  const auto again = scene::parse_scenario(s.text, "again.toml");
  CHECK(again.psf.gaussian.sigma_x_px == 1.25);
  CHECK(*again.stars[0].x_px == 12.5);
  CHECK(again.detector.noise.read_noise_e == 7.0);
  // Without overrides the text is the file's own.
  CHECK(with(kStars, {}).text == kStars);
}

TEST_CASE("Override (--set) values are validated exactly like keys in the file, and messages name the override",
          "[scenario][overrides]") {
  using Catch::Matchers::StartsWith;
  CHECK_THAT(override_error(kStars, {"psf.sigma_px=1e300"}),
             StartsWith("--set psf.sigma_px=1e300: key 'psf.sigma_px':") && Contains("1000 px"));
  CHECK_THAT(override_error(kStars, {"psf.quadrature.order=4294967304"}),
             StartsWith("--set psf.quadrature.order=4294967304: key 'psf.quadrature.order'") && Contains("1..64"));
  CHECK_THAT(override_error(kStars, {"psf.sigma_px=wide"}), Contains("'psf.sigma_px'") && Contains("expected a number"));
  CHECK_THAT(override_error(kStars, {"psf.sigmaa_px=1"}),
             StartsWith("--set psf.sigmaa_px=1: key 'psf.sigmaa_px': unknown key"));
  CHECK_THAT(override_error(kStars, {"microstep.positions=5"}),
             StartsWith("--set microstep.positions=5: section [microstep]") && Contains("not read by starsim render"));
  CHECK_THAT(override_error(kStars, {"star[id=7].x_px=1"}),
             Contains("no [[star]] has id = 7") && Contains("5, 9"));
  CHECK_THAT(override_error(kStars, {"star[2].x_px=1"}), Contains("indices are 0..1"));
  CHECK_THAT(override_error(kStars, {"psf.sigma_px.x=1"}), Contains("'psf.sigma_px' is a number, not a table"));
  CHECK_THAT(override_error(kStars, {"star[0]=1"}), Contains("needs a key after the selector"));
  CHECK_THAT(override_error(kStars, {"sigma"}), Contains("expected KEY=VALUE"));
  CHECK_THAT(override_error(kStars, {"=3"}), Contains("expected KEY=VALUE"));
  CHECK_THAT(override_error(kStars, {"psf..sigma_px=1"}), Contains("not a key name"));
  CHECK_THAT(override_error(kBase, {"star[0].x_px=1"}), Contains("no [[star]] tables"));
  // A value with an '=' in it, and a selector value with one.
  CHECK(with(kStars, {"psf.model=gaussian"}).psf.model == scene::PsfModel::Gaussian);
  CHECK(scene::parse_override("a[name=x=y].b=c=d").key == "a[name=x=y].b");
  CHECK(scene::parse_override("a[name=x=y].b=c=d").value == "c=d");
}

TEST_CASE("Field aberrations apply to every PSF model: an Airy, defocus or elliptical PSF grows off axis",
          "[scenario][psf]") {
  const std::string field = "[psf.field]\ncurvature_px_per_deg2 = 0.004\nastigmatism_px_per_deg2 = 0.008\n"
                            "coma_px_per_deg = 0.05\n";
  const std::string stars = "[[star]]\nx_px = 30.0\ny_px = 20.0\nelectrons = 1000.0\n";
  for (const std::string& psf : {std::string("model = \"airy\"\naperture_mm = 10.0\n"),
                                std::string("model = \"defocus\"\ncore = \"gaussian\"\nsigma_px = 0.4\ndefocus_blur_px = 1.5\n"),
                                std::string("model = \"gaussian\"\nsigma_x_px = 0.6\nsigma_y_px = 0.4\n")}) {
    INFO(psf);
    const auto s = scene::parse_scenario(kBase + "[psf]\n" + psf + field + stars, "f.toml");
    REQUIRE(s.psf.field_dependent);
    const optics::PsfPtr axis = scene::build_psf(s.psf, 0.0, 0.0), edge = scene::build_psf(s.psf, 8.0, 0.0);
    // Off axis the spot is wider along the radial direction (x here) and keeps its light centroid.
    double wa = 0, we = 0, fa = 0, fe = 0, mx = 0;
    for (double y = -8; y < 8; y += 0.05)
      for (double x = -8; x < 8; x += 0.05) {
        const double da = axis->density(x, y), de = edge->density(x, y);
        fa += da, fe += de, wa += da * x * x, we += de * x * x, mx += de * x;
      }
    CHECK(we / fe > 1.5 * wa / fa);
    CHECK(std::abs(mx / fe) < 0.01);
  }
}
