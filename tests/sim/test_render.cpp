// Rendering: exact pixel integration reproduces the analytic S-curve, windows
// equal the full frame, and frames are reproducible for any thread count.
#include <catch2/catch.hpp>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <string>

#include "starsim/detector/pixel_response.h"
#include "starsim/optics/camera.h"
#include "starsim/optics/gaussian.h"
#include "starsim/core/error.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

using namespace starsim;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Centre-of-gravity bias of a Gaussian of width sigma at sub-pixel offset u
// from a pixel centre, sensitive width ff centred in the pixel, unlimited
// window, no threshold (docs/physics.md section 2.2).
double analytic_bias(double u, double sigma, double ff) {
  double num = 0, den = ff;
  for (int k = 1; k <= 60; ++k) {
    const double g = std::exp(-2 * kPi * kPi * sigma * sigma * k * k);
    if (g < 1e-30) break;
    const double s = std::sin(kPi * ff * k), c = std::cos(kPi * ff * k);
    num += g * (ff * c / k - s / (kPi * k * k) - 4 * kPi * sigma * sigma * s) * std::sin(2 * kPi * k * u) / kPi;
    den += 2 * s / (kPi * k) * g * std::cos(2 * kPi * k * u);
  }
  return num / den;
}

// Plain centre of gravity of a window image, full-frame coordinates.
std::pair<double, double> cog(const ImageD& img) {
  double s = 0, sx = 0, sy = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const double v = img(x, y);
      s += v;
      sx += v * (x + img.origin_x());
      sy += v * (y + img.origin_y());
    }
  return {sx / s, sy / s};
}

}  // namespace

TEST_CASE("Noise-free centre of gravity of rendered stars matches the analytic S-curve to 1e-6 px",
          "[render][physics]") {
  scene::RenderSettings rs;
  rs.flux_eps = 1e-15;
  rs.max_radius_px = 64;
  for (const double ff : {1.0, 0.5}) {
    detector::PixelResponseParams pr;
    pr.fill_x = ff;
    pr.fill_y = ff;
    const auto ap = pr.aperture();
    for (const double sigma : {0.3, 0.4, 0.5, 0.8}) {
      const optics::GaussianPsf psf(optics::GaussianParams::circular(sigma));
      double max_err = 0, max_bias = 0;
      for (int i = 0; i <= 40; ++i) {
        const double u = -0.5 + i / 40.0;  // sweep over one pixel
        const double x = 50 + u, y = 40.0 - 0.37 * u;
        ImageD img(Window{20, 10, 60, 60});
        render::add_star(img, psf, x, y, 1e4, ap, rs);
        const auto [cx, cy] = cog(img);
        max_err = std::max(max_err, std::abs((cx - x) - analytic_bias(u, sigma, ff)));
        max_err = std::max(max_err, std::abs((cy - y) - analytic_bias(-0.37 * u, sigma, ff)));
        max_bias = std::max(max_bias, std::abs(cx - x));
      }
      INFO("ff " << ff << " sigma " << sigma << " max |bias| " << max_bias << " px");
      CHECK(max_err < 1e-6);
      if (ff == 1.0 && sigma == 0.3) CHECK(max_bias == Approx(0.054).margin(0.001));  // docs/physics.md section 2.2
      if (ff == 1.0 && sigma == 0.4) CHECK(max_bias == Approx(0.0135).margin(0.0005));
    }
  }
}

namespace {

const char* kScene = R"(
[scene]
exposure_s = 0.05
seed = 99
[camera]
width_px = 300
height_px = 200
fov_x_deg = 10
[psf]
sigma_px = 1.1
[detector]
prnu_rms = 0.02
background_e_per_px_s = 500
dark_current_e_per_s = 100
dsnu_e_per_s = 10
full_well_e = 30000
read_noise_e = 10
gain_e_per_dn = 3
bias_dn = 50
adc_bits = 14
[[star]]
x_px = 100.3
y_px = 80.8
electrons = 200000
[[star]]
x_px = 205.0
y_px = 120.45
electrons = 5000
[[star]]
field_x_deg = -3.0
field_y_deg = 2.0
electrons = 20000
)";

}  // namespace

TEST_CASE("A window render equals the full-frame render at the same pixels", "[render]") {
  const render::Scene sc(scene::parse_scenario(kScene, "test.toml"));
  const ImageF full = sc.render(3, 99);
  const Window w{90, 70, 25, 30};
  const ImageF win = sc.render(3, 99, w);
  REQUIRE(win.window() == w);
  bool same = true;
  for (int y = 0; y < w.height; ++y)
    for (int x = 0; x < w.width; ++x) same = same && win(x, y) == full(x + w.x0, y + w.y0);
  CHECK(same);
}

TEST_CASE("Frames are bit-identical for 1 and 2 threads, and differ between seeds and frames", "[render]") {
  const render::Scene sc(scene::parse_scenario(kScene, "test.toml"));
  ImageF a, b;
  tbb::task_arena(1).execute([&] { a = sc.render(0, 7); });
  tbb::task_arena(2).execute([&] { b = sc.render(0, 7); });
  REQUIRE(a.size() == b.size());
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
  const ImageF c = sc.render(0, 8), d = sc.render(1, 7);
  CHECK(std::memcmp(a.data(), c.data(), a.size() * sizeof(float)) != 0);
  CHECK(std::memcmp(a.data(), d.data(), a.size() * sizeof(float)) != 0);
}

TEST_CASE("Stars given by field angles land where the camera projects them and carry their flux",
          "[render]") {
  const render::Scene sc(scene::parse_scenario(kScene, "test.toml"));
  REQUIRE(sc.stars().size() == 3);
  const auto& s2 = sc.stars()[2];
  const auto p = sc.camera().project(-3.0, 2.0);
  CHECK(s2.x_px == Approx(p.x_px));
  CHECK(s2.y_px == Approx(p.y_px));
  CHECK(s2.x_px < 150);  // negative field x is to the left of the principal point
  // Expected electrons of an isolated star sum to its flux (fill factor 1).
  const ImageD e = sc.expected_electrons(Window{190, 105, 30, 30});
  double sum = 0;
  for (double v : e.pixels()) sum += v;
  CHECK(sum == Approx(5000).epsilon(1e-9));
}

TEST_CASE("cos^4 relative illumination scales a star's flux by cos^4 of its field height, and none leaves it",
          "[render]") {
  std::string text = kScene;
  text.replace(text.find("[camera]\n"), 9, "[camera]\nrelative_illumination = \"cos4\"\n");
  const render::Scene plain(scene::parse_scenario(kScene, "test.toml"));
  const render::Scene lit(scene::parse_scenario(text, "test.toml"));
  REQUIRE(lit.stars().size() == plain.stars().size());
  for (std::size_t i = 0; i < plain.stars().size(); ++i) {
    const auto& a = plain.stars()[i];
    const auto& b = lit.stars()[i];
    const double h = optics::field_height_deg(a.field_x_deg, a.field_y_deg) * 3.14159265358979323846 / 180.0;
    CHECK(b.electrons / a.electrons == Approx(std::pow(std::cos(h), 4)).epsilon(1e-12));
    CHECK(lit.camera().relative_illumination(a.field_x_deg, a.field_y_deg) ==
          Approx(std::pow(std::cos(h), 4)).epsilon(1e-12));
  }
  // What is rendered is the dimmed flux: the isolated star of the window test above.
  const ImageD e = lit.expected_electrons(Window{190, 105, 30, 30});
  double sum = 0;
  for (double v : e.pixels()) sum += v;
  CHECK(sum == Approx(5000 * lit.stars()[1].electrons / plain.stars()[1].electrons).epsilon(1e-9));
  CHECK(sum < 4990);
  CHECK(plain.camera().relative_illumination(-3.0, 2.0) == 1.0);
  CHECK(lit.camera().relative_illumination(0.0, 0.0) == 1.0);
  CHECK_THROWS_WITH(scene::parse_scenario(
                        std::string(kScene).replace(std::string(kScene).find("[camera]\n"), 9,
                                                    "[camera]\nrelative_illumination = \"cos3\"\n"),
                        "test.toml"),
                    Catch::Contains("'camera.relative_illumination'") && Catch::Contains("cos4"));
}

TEST_CASE("a relative illumination table is interpolated linearly in field height and held beyond its end",
          "[render]") {
  std::string text = kScene;
  text.replace(text.find("[camera]\n"), 9, "[camera]\nrelative_illumination = [[0.0, 1.0], [2.0, 0.9], [4.0, 0.7]]\n");
  const render::Scene plain(scene::parse_scenario(kScene, "test.toml"));
  const render::Scene lit(scene::parse_scenario(text, "test.toml"));
  const auto& cam = lit.camera();
  CHECK(cam.relative_illumination(0.0, 0.0) == 1.0);
  CHECK(cam.relative_illumination(1.0, 0.0) == Approx(0.95).epsilon(1e-12));
  CHECK(cam.relative_illumination(0.0, -3.0) == Approx(0.8).epsilon(1e-12));
  CHECK(cam.relative_illumination(10.0, 10.0) == 0.7);
  for (std::size_t i = 0; i < plain.stars().size(); ++i) {
    const auto& a = plain.stars()[i];
    CHECK(lit.stars()[i].electrons / a.electrons ==
          Approx(cam.relative_illumination(a.field_x_deg, a.field_y_deg)).epsilon(1e-12));
  }
  auto error_of = [&](const std::string& table) {
    std::string t = kScene;
    t.replace(t.find("[camera]\n"), 9, "[camera]\nrelative_illumination = " + table + "\n");
    try {
      scene::parse_scenario(t, "test.toml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK_THAT(error_of("[[0.0, 1.0], [3.0, 0.9], [2.0, 0.8]]"),
             Catch::Contains("'camera.relative_illumination'") && Catch::Contains("increase"));
  CHECK_THAT(error_of("[[0.0, 1.0], [3.0, 1.5]]"), Catch::Contains("(0, 1]"));
  CHECK_THAT(error_of("[[1.0, 1.0], [3.0, 0.9]]"), Catch::Contains("must be 0 deg"));
  CHECK_THAT(error_of("[[0.0, 1.0]]"), Catch::Contains("at least 2"));
}

TEST_CASE("The banded parallel render equals the detector applied to the full-frame expected image",
          "[render]") {
  const render::Scene sc(scene::parse_scenario(kScene, "test.toml"));
  const ImageF banded = sc.render(2, 5);
  const ImageF direct = sc.detector().expose(sc.expected_electrons(sc.frame()), sc.exposure_s(), 5, 2);
  REQUIRE(banded.size() == direct.size());
  CHECK(std::memcmp(banded.data(), direct.data(), banded.size() * sizeof(float)) == 0);
  const auto fp = sc.detector().fixed_pattern(5, sc.frame());
  ImageF reused(sc.frame());
  sc.render_into(reused, 2, 5, &fp);
  CHECK(std::memcmp(reused.data(), direct.data(), direct.size() * sizeof(float)) == 0);
}

namespace {
scene::Scenario stars_scenario(const std::string& stars, const std::string& extra = "") {
  return scene::parse_scenario("[camera]\nwidth_px = 40\nheight_px = 30\npixel_pitch_um = 5.5\nfocal_length_mm = 25.0\n"
                               "[psf]\nsigma_px = 1.0\n" + extra + stars,
                               "t.toml");
}
}  // namespace

TEST_CASE("The frame size has one home: a scenario's sensor sets the camera and the rendered frame",
          "[render][api]") {
  scene::Scenario s = stars_scenario("[[star]]\nx_px = 5.0\ny_px = 5.0\nelectrons = 100.0\n");
  // Through the C++ API: change the sensor only; the camera follows.
  s.detector.sensor.width_px = 64;
  s.detector.sensor.height_px = 48;
  const render::Scene scene(s);
  CHECK(scene.frame() == Window{0, 0, 64, 48});
  CHECK(scene.camera().frame().width_px == 64);
  CHECK(scene.camera().principal_x_px() == 31.5);  // (W - 1) / 2 of the sensor's W
  CHECK(scene.camera().principal_y_px() == 23.5);
  CHECK(scene.render(0, 1).window() == Window{0, 0, 64, 48});
}

TEST_CASE("A star off the frame or cut by its edge is reported, and the truth keeps its rendered flux",
          "[render][flux]") {
  const scene::Scenario s = stars_scenario(
      "[[star]]\nx_px = 20.0\ny_px = 15.0\nelectrons = 1000.0\n"    // inside: nothing to report
      "[[star]]\nx_px = 0.0\ny_px = 15.0\nelectrons = 1000.0\n"     // on the left edge: about half is lost
      "[[star]]\nx_px = -50.0\ny_px = 15.0\nelectrons = 1000.0\n"   // far off the frame
      "[[star]]\nx_px = 2147483.0\ny_px = 3.0\nelectrons = 1000.0\n");  // very far: no overflow
  const render::Scene scene(s);
  const auto& st = scene.stars();
  REQUIRE(st.size() == 4);
  CHECK(st[0].in_frame);
  CHECK(st[0].flux_in_frame_e == Approx(1000.0).epsilon(1e-9));
  CHECK(st[1].in_frame);
  CHECK(st[1].flux_in_frame_e == Approx(1000.0 * 0.5 * std::erfc(-0.5 / std::sqrt(2.0))).epsilon(1e-6));
  CHECK_FALSE(st[2].in_frame);
  CHECK(st[2].flux_in_frame_e == 0.0);
  CHECK_FALSE(st[3].in_frame);
  REQUIRE(scene.warnings().size() == 3);
  CHECK_THAT(scene.warnings()[0], Catch::Matchers::Contains("t.toml:") && Catch::Matchers::Contains("star 1") &&
                                      Catch::Matchers::Contains("off the frame edge"));
  CHECK_THAT(scene.warnings()[1], Catch::Matchers::Contains("star 2") &&
                                      Catch::Matchers::Contains("outside the 40 x 30 frame"));
  // The rendered frame holds exactly the flux the truth reports (noise-free, fill 1).
  const ImageD e = scene.expected_electrons(scene.frame());
  double sum = 0;
  for (std::size_t i = 0; i < e.size(); ++i) sum += e.data()[i];
  CHECK(sum == Approx(st[0].flux_in_frame_e + st[1].flux_in_frame_e).epsilon(1e-9));
}

TEST_CASE("A wide Airy PSF's window grows to max_radius_px, and what still falls outside is reported",
          "[render][flux]") {
  const std::string airy = "[psf]\nmodel = \"airy\"\naperture_mm = 2.0\nwavelength_nm = 600.0\n";
  auto scn = [&](const std::string& render) {
    return scene::parse_scenario("[camera]\nwidth_px = 300\nheight_px = 300\npixel_pitch_um = 5.5\n"
                                 "focal_length_mm = 25.0\n" + airy + render +
                                 "[[star]]\nx_px = 150.0\ny_px = 150.0\nelectrons = 1e6\n",
                                 "a.toml");
  };
  // The Airy model's own radius hint is 32 px; the renderer grows the window
  // to what flux_eps asks for, up to max_radius_px.
  const render::Scene wide(scn("[render]\nflux_eps = 0.005\nmax_radius_px = 128\n"));
  const auto& w = wide.stars()[0];
  CHECK(w.window_radius_px > 32.0);
  CHECK(w.window_radius_px < 128.0);
  CHECK_FALSE(w.window_capped);
  CHECK(1.0 - w.flux_in_frame_e / w.electrons <= 0.005 * (1 + 1e-6));
  CHECK(wide.warnings().empty());
  // With a tight flux_eps the cap is reached: the loss is reported and recorded.
  const render::Scene capped(scn("[render]\nflux_eps = 1e-6\nmax_radius_px = 64\n"));
  const auto& c = capped.stars()[0];
  CHECK(c.window_radius_px == 64.0);
  CHECK(c.window_capped);
  CHECK(1.0 - c.flux_in_frame_e / c.electrons > 1e-3);
  REQUIRE(capped.warnings().size() == 1);
  CHECK_THAT(capped.warnings()[0], Catch::Matchers::Contains("render.max_radius_px"));
}
