// The micro-step driver: geometry, the analytic S-curve, frames on disk and
// bad input (Hu 2017 section 3; docs/physics.md sections 2-4).
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "experiments_test_util.h"
#include "starsim/analysis/compensation_methods.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_run.h"
#include "starsim/experiments/microstep_study.h"
#include "starsim/io/fits.h"
#include "starsim/io/frames.h"
#include "starsim/render/scene.h"

using namespace starsim;
using namespace starsim::experiments;
using starsim::experiments::test::fresh_dir;
using starsim::experiments::test::small_scenario;

namespace {

// Centre-of-gravity bias of a pixel-integrated Gaussian, ff = 1, no window,
// no threshold (docs/physics.md section 2.2):
//   bias(u) = sum_k (-1)^k / (pi k) exp(-2 pi^2 sigma^2 k^2) sin(2 pi k u).
double analytic_bias(double u, double sigma) {
  double b = 0;
  for (int k = 1; k <= 40; ++k)
    b += (k % 2 ? -1.0 : 1.0) / (M_PI * k) * std::exp(-2 * M_PI * M_PI * sigma * sigma * k * k) *
         std::sin(2 * M_PI * k * u);
  return b;
}

// The one-line InputError message of f(), or "" if it does not throw.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string analytic_scenario(double sigma) {
  std::ostringstream o;
  o << R"([scene]
seed = 3
[camera]
width_px = 2048
height_px = 2048
fov_x_deg = 18.0
[psf]
model = "gaussian"
sigma_px = )" << sigma << R"(
[detector]
adc_bits = 16
[microstep]
electrons = 10000.0
positions = 64
frames_per_position = 1
turntable_error_arcsec = 0.0
window_px = 32
image = "mean_electrons"
[[microstep.run]]
name = "x"
direction_deg = 0.0
start_ux = 0.05
start_uy = 0.3
[centroid]
method = "cog"
threshold = "none"
)";
  return o.str();
}

void write_text(const std::filesystem::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

}  // namespace

TEST_CASE("a noise-free unthresholded centre of gravity follows the analytic S-curve series within 1e-6 px",
          "[microstep][physics]") {
  for (double sigma : {0.3, 0.4}) {
    const MicrostepScenario s = parse_microstep_scenario(analytic_scenario(sigma), "analytic.toml");
    const MeasuredRun m = simulate_run(s, s.runs[0]);
    const analysis::AxisSeries series = analysis::analyse(m.axis_run(analysis::Axis::X));
    std::vector<double> model(m.positions.size());
    double max_bias = 0, max_dev = 0;
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
      const auto& p = m.positions[i];
      const double b = analytic_bias(p.true_x, sigma);
      model[i] = p.true_x + b;
      max_bias = std::max(max_bias, std::abs(b));
      max_dev = std::max(max_dev, std::abs((p.mean_x - p.true_x) - b));
    }
    INFO("sigma " << sigma << ": max |bias| " << max_bias << " px, max deviation " << max_dev << " px");
    CHECK(max_bias > (sigma < 0.35 ? 0.05 : 0.012));  // the curve is there (0.054, 0.0135 px)
    CHECK(max_dev < 1e-6);
    // DX (Eq. 6-7) of the measured run equals the differences of the series.
    std::vector<double> dx(model.size() - 1);
    double mean = 0;
    for (std::size_t i = 0; i + 1 < model.size(); ++i) mean += dx[i] = model[i + 1] - model[i];
    mean /= double(dx.size());
    double max_dx = 0;
    for (std::size_t i = 0; i < dx.size(); ++i) max_dx = std::max(max_dx, std::abs(series.DX[i] - (dx[i] - mean)));
    CHECK(max_dx < 1e-6);
    CHECK(analysis::sample_std(series.DX) > (sigma < 0.35 ? 0.005 : 0.001));
  }
}

TEST_CASE("turntable errors are reproducible with the requested 1-sigma spread per axis", "[microstep]") {
  const MicrostepScenario s =
      parse_microstep_scenario(small_scenario("positions = 4000\nturntable_error_arcsec = 0.25\nwindow_px = 160\n"), "t.toml");
  const auto a = trajectory(s, s.runs[0]), b = trajectory(s, s.runs[0]);
  RunSpec other = s.runs[0];
  other.index = 1;
  const auto c = trajectory(s, other);
  double sx = 0, sxx = 0, syy = 0;
  int same = 0, differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double ex = (a[i].actual_x_deg - a[i].commanded_x_deg) * 3600, ey = (a[i].actual_y_deg - a[i].commanded_y_deg) * 3600;
    sx += ex;
    sxx += ex * ex;
    syy += ey * ey;
    same += a[i].actual_x_deg == b[i].actual_x_deg && a[i].actual_y_deg == b[i].actual_y_deg;
    differ += a[i].actual_x_deg != c[i].actual_x_deg;
    if (i > 0) CHECK(a[i].commanded_x_deg - a[i - 1].commanded_x_deg == Approx(1.0 / 3600).epsilon(1e-9));
  }
  const double n = double(a.size());
  CHECK(same == int(a.size()));
  CHECK(differ == int(a.size()));
  // std of n normal draws: relative standard error 1/sqrt(2n) = 1.1%; allow 5 of them.
  CHECK(std::sqrt(sxx / n) == Approx(0.25).epsilon(5 / std::sqrt(2 * n)));
  CHECK(std::sqrt(syy / n) == Approx(0.25).epsilon(5 / std::sqrt(2 * n)));
  CHECK(std::abs(sx / n) < 5 * 0.25 / std::sqrt(n));
}

TEST_CASE("start_ux and start_uy put the first true position at the requested sub-pixel coordinates",
          "[microstep]") {
  const MicrostepScenario s = parse_microstep_scenario(
      small_scenario("turntable_error_arcsec = 0.0\npositions = 5\n", R"(
[[microstep.run]]
name = "edge"
tilt_deg = 8.0
direction_deg = 90.0
start_ux = 0.125
start_uy = 0.875
)"),
      "s.toml");
  const auto t = trajectory(s, s.runs[0]);
  const optics::Camera cam = s.base.camera_model();
  const auto p = cam.project(t[0].actual_x_deg, t[0].actual_y_deg);
  CHECK(p.x_px - std::floor(p.x_px) == Approx(0.125).margin(1e-9));
  CHECK(p.y_px - std::floor(p.y_px) == Approx(0.875).margin(1e-9));
  CHECK(p.y_px > 1900.0);  // 8 deg along y: 1023.5 + 6465 tan 8 deg
  const auto q = cam.project(t[1].actual_x_deg, t[1].actual_y_deg);
  // One arcsec along y at 8 deg: the radial plate scale there (31.28"/px).
  CHECK(q.y_px - p.y_px == Approx(1.0 / cam.plate_scale(0.0, 8.0).radial_arcsec_per_px).epsilon(1e-4));
  CHECK(q.x_px == Approx(p.x_px).margin(1e-9));
}

TEST_CASE("field_x_deg / field_y_deg start a run at any field point whatever its direction: tilt_deg t along x is field_x_deg t",
          "[microstep]") {
  const auto load = [](const std::string& run) {
    return parse_microstep_scenario(small_scenario("positions = 6\nframes_per_position = 2\n",
                                                   "[[microstep.run]]\nname = \"r\"\nrole = \"calibration\"\n" + run),
                                    "f.toml");
  };
  // The seed's tilt along x and the same start as a field point: the same run, bit for bit.
  const MicrostepScenario a = load("tilt_deg = 8.0\ndirection_deg = 0.0\n");
  const MicrostepScenario b = load("field_x_deg = 8.0\ndirection_deg = 0.0\n");
  const MeasuredRun ra = simulate_run(a, a.runs[0]), rb = simulate_run(b, b.runs[0]);
  REQUIRE(ra.positions.size() == rb.positions.size());
  for (std::size_t i = 0; i < ra.positions.size(); ++i) {
    CHECK(ra.positions[i].mean_x == rb.positions[i].mean_x);
    CHECK(ra.positions[i].true_x == rb.positions[i].true_x);
  }
  // A field point off both axes, moving along y: it starts there, the PSF is that
  // point's, and the motion is along y only.
  const MicrostepScenario c = load("field_x_deg = 3.0\nfield_y_deg = -5.0\ndirection_deg = 90.0\n");
  const auto f = run_field_point(c.runs[0]);
  CHECK(f.x_deg == 3.0);
  CHECK(f.y_deg == -5.0);
  const auto t = trajectory(c, c.runs[0]);
  CHECK(t[0].commanded_x_deg == 3.0);
  CHECK(t[0].commanded_y_deg == -5.0);
  CHECK(t.back().commanded_x_deg == Approx(3.0).margin(1e-12));
  CHECK(t.back().commanded_y_deg - t[0].commanded_y_deg == Approx(5.0 / 3600.0).epsilon(1e-9));
  // Refused: both forms at once, a field point off the frame, a string, beyond 80 deg.
  CHECK_THROWS_WITH(load("field_x_deg = 1.0\ntilt_deg = 2.0\n"),
                    Catch::Contains("'microstep.run[0].field_x_deg'") && Catch::Contains("not both"));
  CHECK_THROWS_WITH(load("field_y_deg = 30.0\n"), Catch::Contains("'microstep.run[0].field_y_deg'") &&
                                                       Catch::Contains("outside"));
  CHECK_THROWS_AS(load("field_x_deg = \"one\"\n"), InputError);
  CHECK_THROWS_AS(load("field_y_deg = 90.0\n"), InputError);
}

TEST_CASE("cos^4 relative illumination dims a run's star by cos^4 of the field height at every position",
          "[microstep]") {
  const std::vector<scene::Override> plain{{"detector.background_e_per_px_s", "0.0"},
                                           {"microstep.image", "\"mean_electrons\""},
                                           {"microstep.turntable_error_arcsec", "0.0"}};
  auto lit = plain;
  lit.push_back({"camera.relative_illumination", "\"cos4\""});
  const std::string text = small_scenario("positions = 4\nframes_per_position = 1\n",
                                          "[[microstep.run]]\nname = \"r\"\nrole = \"calibration\"\ntilt_deg = 8.0\n");
  const MicrostepScenario a = parse_microstep_scenario(text, "i.toml", ".", plain);
  const MicrostepScenario b = parse_microstep_scenario(text, "i.toml", ".", lit);
  const auto traj = trajectory(b, b.runs[0]);
  auto total = [](const ImageF& img) {
    double sum = 0;
    for (float v : img.pixels()) sum += v;
    return sum;
  };
  for (int i = 0; i < 4; ++i) {
    const double h = optics::field_height_deg(traj[std::size_t(i)].actual_x_deg, traj[std::size_t(i)].actual_y_deg);
    const double ratio = total(render_position(b, b.runs[0], traj, i)[0]) /
                         total(render_position(a, a.runs[0], trajectory(a, a.runs[0]), i)[0]);
    CHECK(ratio == Approx(std::pow(std::cos(h * M_PI / 180.0), 4)).epsilon(1e-6));
    CHECK(ratio == Approx(0.9616).margin(2e-4));  // cos^4 8 deg = 0.96163
  }
}

TEST_CASE("frames written to disk and analysed from disk give the in-memory numbers bit for bit",
          "[microstep][io]") {
  const std::string text = small_scenario("positions = 12\nframes_per_position = 3\n");
  const MicrostepScenario s = parse_microstep_scenario(text, "disk.toml");
  const MeasuredRun mem = simulate_run(s, s.runs[0]);
  for (const std::string fmt : {"fits", "png", "exr"}) {
    const auto dir = fresh_dir("disk_" + fmt);
    const auto csv = write_run_frames(s, s.runs[0], dir, fmt);
    // The files hold exactly the rendered frames, origin included.
    const auto traj = trajectory(s, s.runs[0]);
    const auto frames = render_position(s, s.runs[0], traj, 4);
    ImageF f = io::read_frame(dir / ("p004_f02." + fmt));
    REQUIRE(f.width() == frames[2].width());
    CHECK(std::equal(f.pixels().begin(), f.pixels().end(), frames[2].pixels().begin()));
    const MeasuredRun disk = measure_run_from_disk(s, s.runs[0], csv);
    REQUIRE(disk.positions.size() == mem.positions.size());
    for (std::size_t i = 0; i < mem.positions.size(); ++i) {
      INFO(fmt << " position " << i);
      const auto &a = mem.positions[i], &b = disk.positions[i];
      CHECK(a.mean_x == b.mean_x);
      CHECK(a.mean_y == b.mean_y);
      CHECK(a.stderr_x == b.stderr_x);
      CHECK(a.stderr_y == b.stderr_y);
      CHECK(a.true_x == b.true_x);
      CHECK(a.true_y == b.true_y);
      CHECK(a.frames_ok == b.frames_ok);
    }
    if (fmt == "fits") {
      // The same through the scenario: frames_csv replaces the simulation.
      const std::string disk_text =
          small_scenario("positions = 12\nframes_per_position = 3\n",
                         "[[microstep.run]]\nname = \"cal\"\nrole = \"calibration\"\nframes_csv = \"" + csv.string() + "\"\n");
      const MicrostepResults rd = compute_microstep(parse_microstep_scenario(disk_text, "d.toml"));
      const MicrostepResults rm = compute_microstep(s);
      for (const char* method : {"none", "polynomial", "sine", "integrated", "position"}) {
        INFO(method);
        const MethodResult* a = rm.result("cal", analysis::Axis::X, method);
        const MethodResult* b = rd.result("cal", analysis::Axis::X, method);
        REQUIRE(a);
        REQUIRE(b);
        CHECK(a->metrics.step.std_before == b->metrics.step.std_before);
        CHECK((std::isnan(a->metrics.step.std_after) || a->metrics.step.std_after == b->metrics.step.std_after));
        CHECK((std::isnan(a->metrics.position.rms_after) ||
               a->metrics.position.rms_after == b->metrics.position.rms_after));
      }
      CHECK(rd.runs[0].measured.source == csv.string());
    }
  }
}

TEST_CASE("a small ROI around the star gives the whole-window centroid", "[microstep]") {
  const std::string ms = "positions = 6\nframes_per_position = 2\nimage = \"mean_dn\"\n";
  const MicrostepScenario whole = parse_microstep_scenario(small_scenario(ms), "a.toml");
  const MicrostepScenario roi = parse_microstep_scenario(small_scenario(ms, "", "roi_half_px = 4\n"), "b.toml");
  const MeasuredRun a = simulate_run(whole, whole.runs[0]), b = simulate_run(roi, roi.runs[0]);
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    CHECK(a.positions[i].mean_x == Approx(b.positions[i].mean_x).margin(1e-12));
    CHECK(a.positions[i].mean_y == Approx(b.positions[i].mean_y).margin(1e-12));
  }
  // A threshold estimated from each frame (background + k sigma) also finds the star.
  const MicrostepScenario k = parse_microstep_scenario(
      small_scenario("positions = 6\nframes_per_position = 2\n", "", "",
                     "method = \"threshold_cog\"\nthreshold = \"k_sigma\"\nk_sigma = 8.0\n"),
      "k.toml");
  const MeasuredRun c = simulate_run(k, k.runs[0]);
  for (const auto& p : c.positions) CHECK(std::abs(p.mean_x - p.true_x) < 0.6);
}

TEST_CASE("bad micro-step input gives clear one-line errors", "[microstep][errors]") {
  auto parse = [](const std::string& text) { return [text] { parse_microstep_scenario(text, "bad.toml"); }; };
  auto one_line = [](const std::string& m) { return !m.empty() && m.find('\n') == std::string::npos; };

  std::string m = error_of(parse(small_scenario("positions = 2\n")));
  INFO(m);
  CHECK(one_line(m));
  CHECK(m.find("bad.toml:") == 0);
  CHECK(m.find("microstep.positions") != std::string::npos);
  CHECK(m.find("must be in 3..100000, got 2") != std::string::npos);

  m = error_of(parse(small_scenario("step_arcsec = 0.0\n")));
  CHECK(one_line(m));
  CHECK(m.find("microstep.step_arcsec") != std::string::npos);

  m = error_of(parse(small_scenario("frames_per_postion = 3\n")));
  CHECK(one_line(m));
  CHECK(m.find("did you mean 'frames_per_position'") != std::string::npos);

  m = error_of(parse(small_scenario("", "", "\n[compensation]\nmethods = [\"polynomial\", \"spline\"]\n")));
  CHECK(m.find("compensation.methods") != std::string::npos);

  m = error_of(parse(small_scenario() + "\n[[star]]\nx_px = 10.0\ny_px = 10.0\nelectrons = 1.0\n"));
  CHECK(m.find("remove [[star]]") != std::string::npos);

  // An order the data cannot support: 9 steps, 31 coefficients.
  m = error_of([] {
    compute_microstep(parse_microstep_scenario(
        small_scenario("positions = 10\nframes_per_position = 2\n", "", "\n[compensation]\norder = 30\n"), "o.toml"));
  });
  INFO(m);
  CHECK(one_line(m));
  CHECK(m.find("compensation.order") != std::string::npos);
  CHECK(m.find("run 'cal'") != std::string::npos);

  // Frames on disk: a missing file, a frame of another size, too few positions, no motion.
  const MicrostepScenario s = parse_microstep_scenario(small_scenario("positions = 5\nframes_per_position = 2\n"), "d.toml");
  const auto dir = fresh_dir("bad_frames");
  const auto csv = write_run_frames(s, s.runs[0], dir, "fits");
  std::filesystem::rename(dir / "p001_f00.fits", dir / "moved.fits");
  m = error_of([&] { measure_run_from_disk(s, s.runs[0], csv); });
  CHECK(one_line(m));
  CHECK(m.find("angles.csv:6") != std::string::npos);  // 3 comment/header lines, then rows
  CHECK(m.find("p001_f00.fits' does not exist") != std::string::npos);
  std::filesystem::rename(dir / "moved.fits", dir / "p001_f00.fits");

  io::FrameMeta meta;
  meta.adc_bits = 8;
  io::write_fits(dir / "p003_f01.fits", ImageF(20, 20, 10.0f), meta);
  m = error_of([&] { measure_run_from_disk(s, s.runs[0], csv); });
  CHECK(one_line(m));
  CHECK(m.find("is 20 x 20 px") != std::string::npos);

  write_text(dir / "two.csv", "position,frame,angle_x_deg,angle_y_deg,file\n0,0,0,0,p000_f00.fits\n1,0,0,0,p000_f01.fits\n");
  m = error_of([&] { measure_run_from_disk(s, s.runs[0], dir / "two.csv"); });
  CHECK(m.find("needs at least 3") != std::string::npos);

  write_text(dir / "still.csv",
             "position,frame,angle_x_deg,angle_y_deg,file\n0,0,0,0,p000_f00.fits\n1,0,0,0,p000_f00.fits\n"
             "2,0,0,0,p000_f00.fits\n3,0,0,0,p000_f00.fits\n");
  const std::string still = small_scenario(
      "positions = 5\n", "[[microstep.run]]\nname = \"still\"\nrole = \"calibration\"\nframes_csv = \"" +
                             (dir / "still.csv").string() + "\"\n");
  m = error_of([&] { compute_microstep(parse_microstep_scenario(still, "still.toml")); });
  INFO(m);
  CHECK(one_line(m));
  CHECK(m.find("zero step") != std::string::npos);

  write_text(dir / "nofile.csv", "position,frame,angle_x_deg,angle_y_deg\n0,0,0,0\n");
  m = error_of([&] { measure_run_from_disk(s, s.runs[0], dir / "nofile.csv"); });
  CHECK(m.find("no column 'file'") != std::string::npos);
}

TEST_CASE("a micro-step run on a 30000 x 30000 sensor is not refused: it allocates only its window",
          "[microstep][limits]") {
  std::string text = small_scenario("positions = 5\nframes_per_position = 2\nwindow_px = 64\n");
  text.replace(text.find("width_px = 2048"), 15, "width_px = 30000");
  text.replace(text.find("height_px = 2048"), 16, "height_px = 30000");
  const MicrostepScenario s = parse_microstep_scenario(text, "big.toml");
  const MeasuredRun m = simulate_run(s, s.runs[0]);
  REQUIRE(m.positions.size() == 5);
  CHECK(std::abs(m.positions[0].true_x - 14999.5) < 1.0);
  // The same sensor is refused by the render driver, which holds the whole frame.
  CHECK_THROWS_WITH(scene::check_frame_memory(scene::parse_scenario(
                        "[camera]\nwidth_px = 30000\nheight_px = 30000\nfov_x_deg = 18.0\n", "r.toml")),
                    Catch::Matchers::Contains("'camera.width_px'") && Catch::Matchers::Contains("GB"));
}

TEST_CASE("a micro-step frame is the render path's: a scene of the scenario's parts and the stepped star",
          "[microstep][render]") {
  const MicrostepScenario s = parse_microstep_scenario(small_scenario("positions = 8\nframes_per_position = 3\n"), "m.toml");
  const auto traj = trajectory(s, s.runs[0]);
  const auto frames = render_position(s, s.runs[0], traj, 5);
  const auto cam = s.base.camera_model();
  const auto p = cam.project(traj[5].actual_x_deg, traj[5].actual_y_deg);
  const auto psf = run_psf_model(s, s.runs[0]);
  const render::Scene scene(render::SceneParts::of(s.base),
                            {render::point_star(p.x_px, p.y_px, s.microstep.electrons, psf,
                                                render::window_radius_px(*psf, s.base.render))});
  const Window win = run_window(s, traj);
  ImageF out(win);
  const auto fp = scene.detector().fixed_pattern(s.base.seed, win);
  // Frame f of position 5 of run 0 is detector frame 5 * 3 + f (microstep_run.h).
  scene.render_into(out, 5 * 3 + 1, s.base.seed, &fp);
  REQUIRE(frames.size() == 3);
  CHECK(out.window() == frames[1].window());
  bool same = true;
  for (int y = 0; y < out.height(); ++y)
    for (int x = 0; x < out.width(); ++x) same = same && out(x, y) == frames[1](x, y);
  CHECK(same);
}

TEST_CASE("compensation.model evaluates a saved model exactly as the fit it was saved from, and refits nothing",
          "[microstep][model]") {
  const std::string runs =
      "[[microstep.run]]\nname = \"cal\"\nrole = \"calibration\"\n"
      "[[microstep.run]]\nname = \"edge\"\ntilt_deg = 8.0\n";
  const std::string text = small_scenario("positions = 12\nframes_per_position = 3\n", runs);
  const MicrostepResults fitted = compute_microstep(parse_microstep_scenario(text, "m.toml"));
  const auto dir = fresh_dir("user_model");
  std::filesystem::create_directories(dir);
  // One position-domain model, and a correction set holding it.
  const auto& integrated = fitted.x_models->models.at("integrated");
  analysis::save_json_file((dir / "one.json").string(), analysis::to_json(*integrated));
  analysis::CorrectionSet set;
  set.x = integrated;
  analysis::save_json_file((dir / "set.json").string(), analysis::to_json(set));
  for (const char* file : {"one.json", "set.json"}) {
    INFO(file);
    const std::string with = text + "\n[compensation]\nmethods = []\nmodel = \"" + file + "\"\n";
    const MicrostepScenario s = parse_microstep_scenario(with, (dir / "m.toml").string(), dir.string());
    CHECK(s.compensation.methods == std::vector<std::string>{"model"});
    const MicrostepResults r = compute_microstep(s);
    for (const char* run : {"cal", "edge"}) {
      const MethodResult* a = fitted.result(run, analysis::Axis::X, "integrated");
      const MethodResult* b = r.result(run, analysis::Axis::X, "model");
      REQUIRE(a);
      REQUIRE(b);
      CHECK(a->metrics.step.std_after == b->metrics.step.std_after);
      CHECK(a->metrics.position.rms_after == b->metrics.position.rms_after);
      CHECK(a->err_std_after == b->err_std_after);
      CHECK_FALSE(r.result(run, analysis::Axis::X, "polynomial"));
    }
  }
  CHECK_THROWS_WITH(parse_microstep_scenario(text + "\n[compensation]\nmodel = \"missing.json\"\n",
                                             (dir / "m.toml").string(), dir.string()),
                    Catch::Contains("'compensation.model'") && Catch::Contains("missing.json"));
}

TEST_CASE("every method of the compensation table is fitted by default (or said why not) under its name, and a "
          "name outside it is refused listing the table",
          "[microstep][methods]") {
  const std::string runs =
      "[[microstep.run]]\nname = \"cal\"\nrole = \"calibration\"\n"
      "[[microstep.run]]\nname = \"edge\"\ntilt_deg = 8.0\n";
  const std::string text = small_scenario("positions = 12\nframes_per_position = 3\n", runs);
  const MicrostepScenario s = parse_microstep_scenario(text, "m.toml");
  CHECK(s.compensation.methods == analysis::compensation_method_names());
  const MicrostepResults r = compute_microstep(s);
  REQUIRE(r.x_models);
  for (const auto& m : analysis::compensation_methods()) {
    INFO(m.name);
    // Fitted, or said why not (fourier2d needs calibration runs at two UY).
    bool noted = false;
    for (const auto& n : r.x_models->notes) noted = noted || n.rfind(std::string(m.name) + " ", 0) == 0;
    CHECK((r.result("edge", analysis::Axis::X, std::string(m.name)) != nullptr || noted));
    CHECK((m.name != "polynomial" || r.result("edge", analysis::Axis::X, "polynomial")));
    const auto it = r.x_models->models.find(std::string(m.name));
    if (it != r.x_models->models.end() && m.domain == analysis::CompensationDomain::Step)
      CHECK(it->second->method() == std::string(m.name));
  }
  // The field grid fits every method but the one derived from one run's fit.
  CHECK(analysis::compensation_method_names(true) ==
        std::vector<std::string>{"polynomial", "sine", "fourier", "position", "fourier2d"});
  const std::string m =
      error_of([&] { parse_microstep_scenario(text + "\n[compensation]\nmethods = [\"spline\"]\n", "m.toml"); });
  CHECK(m.find("'spline' is not one of " + analysis::compensation_method_list()) != std::string::npos);
  CHECK(analysis::compensation_method_list().find("fourier2d") != std::string::npos);
}
