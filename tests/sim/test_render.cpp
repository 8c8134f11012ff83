// Rendering: exact pixel integration reproduces the analytic S-curve, windows
// equal the full frame, and frames are reproducible for any thread count.
#include <catch2/catch.hpp>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>

#include "starsim/detector/pixel_response.h"
#include "starsim/optics/gaussian.h"
#include "starsim/render/scene.h"
#include "starsim/scene/scenario.h"

using namespace starsim;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Centre-of-gravity bias of a Gaussian of width sigma at sub-pixel offset u
// from a pixel centre, sensitive width ff centred in the pixel, unlimited
// window, no threshold (physics.md section 4).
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
      if (ff == 1.0 && sigma == 0.3) CHECK(max_bias == Approx(0.054).margin(0.001));  // physics.md section 4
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

TEST_CASE("The banded parallel render equals the detector applied to the full-frame expected image",
          "[render]") {
  const render::Scene sc(scene::parse_scenario(kScene, "test.toml"));
  const ImageF banded = sc.render(2, 5);
  const ImageF direct = sc.detector().expose(sc.expected_electrons(sc.frame()), sc.scenario().exposure_s, 5, 2);
  REQUIRE(banded.size() == direct.size());
  CHECK(std::memcmp(banded.data(), direct.data(), banded.size() * sizeof(float)) == 0);
  const auto fp = sc.detector().fixed_pattern(5, sc.frame());
  ImageF reused(sc.frame());
  sc.render_into(reused, 2, 5, &fp);
  CHECK(std::memcmp(reused.data(), direct.data(), direct.size() * sizeof(float)) == 0);
}
