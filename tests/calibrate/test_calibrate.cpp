// Calibration (calibrate/calibrate.h): known parameters recovered, degenerate
// ones reported, curve targets, bad files refused by name.
#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../scratch.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/core/error.h"

using namespace starsim;
using namespace starsim::calibrate;
namespace fs = std::filesystem;

namespace {

// Noise-free: mean electrons (no shot, read or ADC noise), no turntable
// error, one frame per position; a centre run and an 8 deg run along x.
const char* kBase = R"([scene]
exposure_s = 0.1
seed = 7

[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0

[psf]
model = "gaussian"
sigma_px = 0.45

[psf.field]
curvature_px_per_deg2 = 0.004

[detector]
fill_x = 0.8
placement = "insensitive_left"
background_e_per_px_s = 100.0
read_noise_e = 30.0
full_well_e = 200000.0
gain_e_per_dn = 40.0
bias_dn = 8.0
adc_bits = 8

[microstep]
electrons = 40000.0
positions = 40
frames_per_position = 1
turntable_error_arcsec = 0.0
window_px = 16
image = "mean_electrons"

[[microstep.run]]
name = "centre_x"
direction_deg = 0.0
role = "calibration"

[[microstep.run]]
name = "edge_x"
tilt_deg = 8.0
direction_deg = 0.0

[centroid]
method = "threshold_cog"
threshold_dn = 1500.0

[compensation]
order = 5
methods = ["polynomial", "sine"]
)";

fs::path scratch() {
  static starsim::test::ScratchRoot root("calibrate");
  return root.path();
}

std::string write_base() {
  const fs::path p = scratch() / "base.toml";
  std::ofstream(p) << kBase;
  return p.string();
}

const char* kParams = R"(
[[calibrate.parameter]]
key = "psf.sigma_px"
min = 0.3
max = 0.6
start = 0.35

[[calibrate.parameter]]
key = "detector.fill_x"
min = 0.6
max = 1.0
start = 0.95
)";

std::string targets_text(double a, double b, double c) {
  std::ostringstream t;
  t.precision(17);
  t << "\n[[calibrate.target]]\nname = \"centre std(DX)\"\nrun = \"centre_x\"\nvalue = " << a << "\nrel_sigma = 0.01\n"
    << "\n[[calibrate.target]]\nname = \"centre RMS error\"\nrun = \"centre_x\"\nmetric = \"rms_error\"\nvalue = " << b
    << "\nrel_sigma = 0.01\n"
    << "\n[[calibrate.target]]\nname = \"edge std(DX)\"\nrun = \"edge_x\"\nvalue = " << c << "\nrel_sigma = 0.01\n";
  return t.str();
}

std::string header(const std::string& optimizer) {
  return "[calibrate]\nbase = \"base.toml\"\nreplicates = 1\n\n[calibrate.optimizer]\n" + optimizer + "\n";
}

}  // namespace

TEST_CASE("a reduced noise-free calibration recovers two known parameters within 1%", "[calibrate]") {
  const std::string dir = fs::path(write_base()).parent_path().string();
  // The targets: the model's own figures at the truth (sigma 0.47 px, fill
  // 0.83), off the centre of the bounds where DIRECT samples first.
  CalibrationSpec probe = parse_calibration(header("global = \"none\"\nlocal = \"bobyqa\"") + kParams +
                                                targets_text(0.03, 0.1, 0.03),
                                            "probe.toml", dir);
  const Evaluation truth = evaluate(probe, {0.47, 0.83});
  REQUIRE(truth.failure.empty());
  REQUIRE(truth.model.size() == 3);
  const CalibrationSpec spec = parse_calibration(
      header("global = \"direct_l\"\nglobal_evaluations = 40\nlocal = \"bobyqa\"\nlocal_evaluations = 120\n"
             "xtol_rel = 1e-7") +
          kParams + targets_text(truth.model[0], truth.model[1], truth.model[2]),
      "cal.toml", dir);
  REQUIRE(spec.runs == std::vector<std::string>{"centre_x", "edge_x"});
  const CalibrationResult r = run_calibration(spec);
  INFO("sigma " << r.best.theta[0] << " fill " << r.best.theta[1] << " chi2 " << r.best.objective);
  CHECK(std::abs(r.best.theta[0] / 0.47 - 1) < 0.01);
  CHECK(std::abs(r.best.theta[1] / 0.83 - 1) < 0.01);
  CHECK(r.best.objective < 0.01);
  REQUIRE(r.parameters.size() == 2);
  CHECK(r.parameters[0].status == "determined");
  CHECK(r.parameters[1].status == "determined");
  // The evaluation budget holds: global + local + the curvature's 2P.
  CHECK(r.evaluations <= 40 + 120 + 4 + 1);
}

TEST_CASE("a parameter the targets do not see is reported degenerate", "[calibrate]") {
  const std::string dir = fs::path(write_base()).parent_path().string();
  // Read noise does not enter a noise-free image: no target can see it.
  const std::string text = header("global = \"none\"\nlocal = \"bobyqa\"\nlocal_evaluations = 40") + kParams +
                           "\n[[calibrate.parameter]]\nkey = \"detector.read_noise_e\"\nmin = 1.0\nmax = 50.0\n" +
                           targets_text(0.03, 0.1, 0.03);
  const CalibrationResult r = run_calibration(parse_calibration(text, "cal.toml", dir));
  REQUIRE(r.parameters.size() == 3);
  CHECK(r.parameters[2].status == "degenerate");
  REQUIRE(r.singular_values.size() == 3);
  CHECK(r.singular_values.back() < 1e-6);
  CHECK(std::abs(r.singular_vectors.back()[2]) > 0.99);
}

TEST_CASE("evaluations are the same on any thread count and with common random numbers at every point",
          "[calibrate]") {
  const std::string dir = fs::path(write_base()).parent_path().string();
  const std::string text = "[calibrate]\nbase = \"base.toml\"\nreplicates = 3\nset = [\"microstep.image=\\\"dn\\\"\", "
                           "\"microstep.turntable_error_arcsec=0.25\", \"centroid.threshold_dn=40.0\"]\n" +
                           std::string(kParams) + targets_text(0.03, 0.1, 0.03);
  const CalibrationSpec spec = parse_calibration(text, "cal.toml", dir);
  const Evaluation a = evaluate(spec, {0.45, 0.8});
  Evaluation b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    b = evaluate(spec, {0.45, 0.8});
  }
  REQUIRE(a.failure.empty());
  CHECK(a.model == b.model);
  CHECK(a.objective == b.objective);
  // Replicates differ (noise), and their standard error is reported.
  CHECK(a.model_se[0] > 0);
  // Common random numbers: a small step in theta moves the figure by much less than the replicate spread.
  const Evaluation c = evaluate(spec, {0.4505, 0.8});
  CHECK(std::abs(c.model[0] - a.model[0]) < a.model_se[0]);
}

TEST_CASE("a curve target fits the PSF width to a lab's measured frames", "[calibrate]") {
  // The lab example's frames were made with sigma 0.40 px (scenarios/examples/lab/lab.toml).
  const std::string lab = std::string(STARSIM_SOURCE_DIR) + "/scenarios/examples/lab/lab.toml";
  const std::string text = "[calibrate]\nbase = \"" + lab +
                           "\"\nreplicates = 2\n\n[calibrate.optimizer]\nglobal = \"direct_l\"\nglobal_evaluations = 20\n"
                           "local = \"bobyqa\"\nlocal_evaluations = 30\n\n"
                           "[[calibrate.parameter]]\nkey = \"psf.sigma_px\"\nmin = 0.25\nmax = 0.7\n\n"
                           "[[calibrate.target]]\nname = \"centre S-curve\"\nrun = \"centre_x\"\nbins = 8\n";
  const CalibrationSpec spec = parse_calibration(text, "cal.toml", scratch().string());
  REQUIRE(spec.targets[0].curve);
  REQUIRE(spec.targets[0].curve_value.size() == 8);
  const CalibrationResult r = run_calibration(spec);
  INFO("sigma " << r.best.theta[0] << " +- " << r.parameters[0].sigma << " chi2 " << r.best.objective);
  CHECK(std::abs(r.best.theta[0] - 0.40) < std::max(0.02, 3 * r.parameters[0].sigma));
  CHECK(r.parameters[0].sigma < 0.05);
  // Far from the truth the curve does not fit.
  CHECK(evaluate(spec, {0.6}).objective > 4 * r.best.objective + 10);
}

TEST_CASE("bad calibration files are refused naming the key", "[calibrate][errors]") {
  const std::string dir = fs::path(write_base()).parent_path().string();
  auto refused = [&](const std::string& text, const std::string& expect) {
    try {
      parse_calibration(text, "cal.toml", dir);
    } catch (const InputError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(expect) != std::string::npos);
      return;
    }
    FAIL("accepted: " << text);
  };
  const std::string t = targets_text(0.03, 0.1, 0.03);
  refused("[calibrate]\nbase = \"base.toml\"\nreplicate = 2\n" + std::string(kParams) + t, "calibrate.replicate");
  refused("[calibrate]\nbase = \"nothere.toml\"\n" + std::string(kParams) + t, "calibrate.base");
  refused("[calibrate]\nbase = \"base.toml\"\n[[calibrate.parameter]]\nkey = \"psf.sigma_px\"\nmin = 0.5\nmax = 0.4\n" + t,
          "greater than min");
  refused("[calibrate]\nbase = \"base.toml\"\n[[calibrate.parameter]]\nkey = \"psf.sigma_px\"\nmin = -0.5\nmax = 0.4\n" + t,
          "psf.sigma_px = -0.5");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"nowhere\"\nvalue = 1.0\nsigma = 0.1\n",
          "no run named 'nowhere'");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"centre_x\"\nvalue = 1.0\nsigma = 0.1\nrel_sigma = 0.1\n",
          "exactly one of sigma or rel_sigma");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"centre_x\"\nmethod = \"fourier2d\"\nvalue = 1.0\nsigma = 0.1\n",
          "not among the base's compensation.methods");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"centre_x\"\nmetric = \"improvement_pct\"\nvalue = 50.0\nsigma = 5.0\n",
          "improvement_pct needs a method");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"centre_x\"\nmethod = \"sine\"\nmetric = \"s_curve\"\n"
              "value = 0.1\nsigma = 0.01\n",
          "corrects steps, not positions");
  refused("[calibrate]\nbase = \"base.toml\"\n" + std::string(kParams) +
              "[[calibrate.target]]\nname = \"a\"\nrun = \"centre_x\"\nbins = 8\n",
          "give frames_csv");
  refused("[calibrate]\nbase = \"base.toml\"\n" + t, "calibrate.parameter");
  refused("[calibrate]\nbase = \"base.toml\"\n[calibrate.optimizer]\nglobal = \"none\"\nlocal = \"none\"\n" +
              std::string(kParams) + t,
          "cannot both be");
}
