// A sensor is one thing (scene/sensor.h): a scenario takes it whole by name,
// study-specific sections beside it; a key the scenario writes wins and is
// listed as a change; the paper's built-in studies name the same sensor.
#include <catch2/catch.hpp>

#include <fstream>
#include <regex>
#include <string>

#include "../scratch.h"
#include "starsim/attitude/attitude_mc.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/scenario.h"
#include "starsim/scene/sensor.h"
#include "starsim/study/fieldgrid.h"
#include "starsim/study/sweep.h"
#include "starsim/study/sweep_run.h"

using namespace starsim;
using Catch::Matchers::Contains;

namespace {

const std::string kStar = "\n[[star]]\nx_px = 100.0\ny_px = 100.0\nelectrons = 5000.0\n";

std::string error_of(const std::string& text, const std::string& dir = ".",
                     const std::vector<scene::Override>& ov = {}) {
  try {
    scene::parse_scenario(text, "s.toml", dir, ov);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool has_change(const scene::SensorInfo& s, const std::string& text) {
  for (const auto& c : s.changes)
    if (c == text) return true;
  return false;
}

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

}  // namespace

TEST_CASE("A scenario naming builtin:hu2017 gets the calibrated sensor's camera, optics and detector", "[sensor]") {
  const auto s = scene::parse_scenario("sensor = \"builtin:hu2017\"\n" + kStar, "s.toml");
  CHECK(s.detector.sensor.width_px == 2048);
  CHECK(s.camera.fov_x_deg.value() == 18.0);
  CHECK(s.psf.gaussian.sigma_x_px == 0.4724);
  CHECK(s.psf.field_dependent);
  CHECK(s.psf.field.coma_px_per_deg == 0.0139);
  CHECK(s.detector.response.fill_x == 0.787);
  CHECK(s.detector.adc.adc_bits == 8);
  CHECK(s.photometry.aperture_m == Approx(0.03));
  CHECK(s.sensor.name == "builtin:hu2017");
  CHECK_THAT(s.sensor.description, Contains("Hu 2017"));
  CHECK(s.sensor.changes.empty());
  // render reads no [centroid] or [compensation]: the sensor's are not an error
  // for it, and the recorded text reproduces the run by itself.
  CHECK_THAT(s.text, Contains("threshold_dn"));
  const auto again = scene::parse_scenario(s.text, "scenario.toml");
  CHECK(again.psf.gaussian.sigma_x_px == 0.4724);
  CHECK(again.sensor.changes.empty());
}

TEST_CASE("A key the scenario or an override sets wins over the sensor's and is listed as a change", "[sensor]") {
  const std::string text = "sensor = \"builtin:hu2017\"\n[detector]\nread_noise_e = 50.0\n" + kStar;
  const auto s = scene::parse_scenario(text, "s.toml");
  CHECK(s.detector.noise.read_noise_e == 50.0);
  CHECK(s.detector.response.fill_x == 0.787);  // the rest of [detector] still the sensor's
  CHECK(has_change(s.sensor, "detector.read_noise_e = 50.0 (sensor: 30.0)"));
  CHECK(s.sensor.changes.size() == 1);
  CHECK_THAT(s.sensor.summary(), Contains("changed here: detector.read_noise_e = 50.0 (sensor: 30.0)"));

  const auto o = scene::parse_scenario(text, "s.toml", ".",
                                       {scene::parse_override("psf.sigma_px=0.6"),
                                        scene::parse_unset("psf.field.coma_px_per_deg")});
  CHECK(o.psf.gaussian.sigma_x_px == 0.6);
  CHECK(o.psf.field.coma_px_per_deg == 0.0);
  CHECK(has_change(o.sensor, "psf.sigma_px = 0.6 (sensor: 0.4724)"));
  CHECK(has_change(o.sensor, "psf.field.coma_px_per_deg removed (sensor: 0.0139)"));
  // A value equal to the sensor's is no change, whatever its spelling.
  CHECK(scene::parse_scenario("sensor = \"builtin:hu2017\"\n[camera]\nwidth_px = 2048\n[detector]\nbias_dn = 8\n" + kStar,
                              "s.toml")
            .sensor.changes.empty());
}

TEST_CASE("sensor_unset removes a sensor key a study's change makes meaningless", "[sensor]") {
  const std::string text = "sensor = \"builtin:hu2017\"\nsensor_unset = [\"detector.prnu_rms\"]\n" + kStar;
  const auto s = scene::parse_scenario(text, "s.toml");
  CHECK(s.detector.response.prnu_rms == 0.0);
  CHECK(has_change(s.sensor, "detector.prnu_rms removed (sensor: 0.01)"));
  CHECK_THAT(error_of("sensor = \"builtin:hu2017\"\nsensor_unset = [\"scene.seed\"]\n" + kStar),
             Contains("s.toml:2: sensor_unset 'scene.seed': not a key of a sensor section"));
  CHECK_THAT(error_of("sensor = \"builtin:hu2017\"\nsensor_unset = [\"detector.nope\"]\n" + kStar),
             Contains("s.toml:2: sensor_unset 'detector.nope': the scenario sets no key 'detector.nope'"));
  CHECK_THAT(error_of("sensor_unset = [\"detector.prnu_rms\"]\n" + kStar),
             Contains("key 'sensor_unset': removes keys of the sensor the scenario names: there is no `sensor` key"));
}

TEST_CASE("A sensor file is found relative to the scenario and its keys are checked at its own lines", "[sensor]") {
  static test::ScratchRoot root("sensor");
  const auto dir = root.path();
  std::filesystem::create_directories(dir / "sensors");
  write(dir / "sensors" / "cam.toml",
        "description = \"a bench camera\"\n[camera]\nwidth_px = 300\nheight_px = 200\nfov_x_deg = 5.0\n"
        "[detector]\nread_noise_e = 3.0\n");
  const auto s = scene::parse_scenario("sensor = \"sensors/cam.toml\"\n" + kStar, "s.toml", dir.string());
  CHECK(s.detector.sensor.width_px == 300);
  CHECK(s.detector.noise.read_noise_e == 3.0);
  CHECK(s.sensor.summary() == "sensors/cam.toml, a bench camera; unchanged");

  write(dir / "sensors" / "typo.toml", "[camera]\nwidth_px = 300\nheight_px = 200\nfov_x_deg = 5.0\n[detector]\nread_nois_e = 3.0\n");
  CHECK_THAT(error_of("sensor = \"sensors/typo.toml\"\n" + kStar, dir.string()),
             Contains("typo.toml:6: key 'detector.read_nois_e': unknown key (did you mean 'read_noise_e'?)"));
  write(dir / "sensors" / "study.toml", "[camera]\nwidth_px = 300\n\n[microstep]\npositions = 3\n");
  CHECK_THAT(error_of("sensor = \"sensors/study.toml\"\n" + kStar, dir.string()),
             Contains("study.toml:4: section [microstep]: not part of a sensor"));
  write(dir / "sensors" / "nested.toml", "sensor = \"builtin:hu2017\"\n");
  CHECK_THAT(error_of("sensor = \"sensors/nested.toml\"\n" + kStar, dir.string()),
             Contains("nested.toml:1: key 'sensor': a sensor file cannot name another sensor"));
  // An out-of-range value in the sensor file is reported at the sensor file's line.
  write(dir / "sensors" / "range.toml", "[camera]\nwidth_px = 300\nheight_px = 200\nfov_x_deg = 5.0\n[detector]\nfill_x = 1.5\n");
  CHECK_THAT(error_of("sensor = \"sensors/range.toml\"\n" + kStar, dir.string()), Contains("range.toml:6: key 'detector.fill_x'"));
}

TEST_CASE("A sensor that cannot be found is a one-line error at the scenario's sensor key", "[sensor]") {
  CHECK_THAT(error_of("sensor = \"builtin:hu2018\"\n" + kStar),
             Contains("s.toml:1: key 'sensor': 'builtin:hu2018' is not a built-in sensor (there is \"builtin:hu2017\")"));
  CHECK_THAT(error_of("\nsensor = \"no/such.toml\"\n" + kStar), Contains("s.toml:2: key 'sensor': "));
  CHECK_THAT(error_of("\nsensor = \"no/such.toml\"\n" + kStar), Contains("no/such.toml"));
  CHECK_THAT(error_of("sensor = 3\n" + kStar), Contains("s.toml:1: key 'sensor': must name a sensor"));
  CHECK_THAT(error_of("sensor = \"builtin:hu2017\"\n" + kStar, ".", {scene::parse_override("sensor=builtin:nope")}),
             Contains("--set sensor=builtin:nope: key 'sensor': 'builtin:nope' is not a built-in sensor"));
}

TEST_CASE("The paper's micro-step, field-grid and attitude defaults name one sensor, builtin:hu2017", "[sensor]") {
  const auto ms = experiments::default_microstep_scenario();
  const auto fg = study::default_fieldgrid_scenario();
  const auto at = attitude::default_attitude_mc_scenario();
  for (const scene::Scenario* s : {&ms.base, &fg.ms.base, &at.calibration.base}) {
    CHECK(s->sensor.name == "builtin:hu2017");
    CHECK(s->psf.gaussian.sigma_x_px == 0.4724);
    CHECK(s->detector.response.fill_x == 0.787);
    CHECK(s->psf.field.astigmatism_px_per_deg2 == 0.0056);
  }
  CHECK(ms.base.sensor.changes.empty());
  CHECK(fg.ms.base.sensor.changes.empty());
  CHECK(ms.centroid.threshold_dn == 132.6);
  CHECK(fg.ms.centroid.threshold_dn == 132.6);
  CHECK(ms.compensation.order == 7);
  // The attitude study changes the centroider's threshold rule for the sky, and says so.
  CHECK(at.calibration.centroid.threshold == experiments::ThresholdRule::KSigma);
  CHECK(at.calibration.base.sensor.changes.size() == 3);
  CHECK(has_change(at.calibration.base.sensor, "centroid.threshold_dn removed (sensor: 132.6)"));
}

TEST_CASE("Every sensor shipped in scenarios/sensors/ is built in, byte for byte, and renders", "[sensor]") {
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(STARSIM_SOURCE_DIR) / "scenarios" / "sensors")) {
    if (e.path().extension() != ".toml") continue;
    INFO(e.path());
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string name = "builtin:" + e.path().stem().string();
    bool built_in = false;
    for (const auto& b : scene::builtin_sensors()) built_in = built_in || ("builtin:" + b.name == name && b.text == text);
    CHECK(built_in);
    const auto s = scene::parse_scenario("sensor = \"" + name + "\"\n" + kStar, "s.toml");
    CHECK(s.sensor.changes.empty());
    CHECK_FALSE(s.sensor.description.empty());
    ++n;
  }
  CHECK(n == int(scene::builtin_sensors().size()));
}

TEST_CASE("A sweep over sensors loads each point on its own sensor, and its fingerprint holds their texts",
          "[sensor][sweep]") {
  static test::ScratchRoot root("sensor_sweep");
  const auto dir = root.path();
  std::string hu;
  for (const auto& b : scene::builtin_sensors()) hu = b.text;
  const std::string wide = std::regex_replace(hu, std::regex("sigma_px = 0\\.4724"), "sigma_px = 0.60");
  write(dir / "wide.toml", wide);
  const std::string sweep = "[sweep]\nbase = \"builtin:hu2017\"\nruns = [\"centre_x\"]\n[[sweep.axis]]\n"
                            "key = \"sensor\"\nvalues = [\"builtin:hu2017\", \"wide.toml\"]\n";
  const auto spec = study::parse_sweep(sweep, (dir / "s.toml").string(), dir.string());
  const auto plan = study::plan_sweep(spec);
  REQUIRE(plan.points.size() == 2);
  CHECK(plan.points[0].scenario.base.psf.gaussian.sigma_x_px == 0.4724);
  CHECK(plan.points[1].scenario.base.psf.gaussian.sigma_x_px == 0.60);
  CHECK(plan.points[1].scenario.base.sensor.name == (dir / "wide.toml").string());  // the sweep file's folder
  CHECK(plan.points[1].label == "sensor=wide.toml");
  const std::string before = study::sweep_fingerprint(spec);
  write(dir / "wide.toml", std::regex_replace(wide, std::regex("read_noise_e = 30.0"), "read_noise_e = 31.0"));
  CHECK(study::sweep_fingerprint(study::parse_sweep(sweep, (dir / "s.toml").string(), dir.string())) != before);
}
