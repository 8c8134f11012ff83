#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/airy.h"

using namespace starsim::optics;
using optics_test::render;

namespace {

// Independent reference: the Airy pattern from std::cyl_bessel_j (Born & Wolf sec. 8.5.2, Mahajan 1986).
double airy_ref(const AiryParams& p, double r_px) {
  const double k = std::numbers::pi * p.pixel_pitch_m / (p.wavelength_m * p.focal_length_m / p.aperture_m);
  const double e = p.obscuration, v = k * r_px;
  auto a = [](double x) { return x == 0 ? 1.0 : 2.0 * std::cyl_bessel_j(1.0, x) / x; };
  const double amp = a(v) - e * e * a(e * v);
  return k * k / (4 * std::numbers::pi * (1 - e * e)) * amp * amp;
}

// lambda N in pixels.
double lambda_n_px(const AiryParams& p) { return p.wavelength_m * p.f_number() / p.pixel_pitch_m; }

// A wide Airy (first dark ring at ~2.4 px) so that brute-force quadrature can resolve it.
AiryParams wide_airy() {
  AiryParams p;
  p.aperture_m = 0.005;
  p.focal_length_m = 0.1;
  p.wavelength_m = 600e-9;
  p.pixel_pitch_m = 6e-6;  // lambda N = 2 px
  return p;
}

}  // namespace

TEST_CASE("Airy profile equals the Bessel closed form to 1e-11 of the peak", "[optics][airy]") {
  for (double eps : {0.0, 0.35}) {
    AiryParams p;
    p.obscuration = eps;
    AiryPsf psf(p);
    const double peak = airy_ref(p, 0);
    CHECK(psf.profile(0) == Approx(peak).epsilon(1e-14));
    double worst = 0;
    // Out to v ~ 5300: covers the interpolation table (v <= 4096) and beyond.
    for (int i = 1; i <= 4000; ++i) {
      const double r = 0.05 * i + 0.0137 * (i % 7);
      worst = std::max(worst, std::abs(psf.profile(r) - airy_ref(p, r)) / peak);
    }
    INFO("obscuration " << eps);
    CHECK(worst < 1e-11);
  }
}

TEST_CASE("Airy first dark ring lies at 1.21967 lambda N", "[optics][airy]") {
  AiryParams p = wide_airy();
  AiryPsf psf(p);
  const double r0 = 1.2196698912665045 * lambda_n_px(p);
  CHECK(p.first_zero_px() == Approx(r0).epsilon(1e-12));
  CHECK(psf.profile(r0) < 1e-20 * psf.profile(0));
  // The minimum of the profile between 1.1 and 1.35 lambda N sits there (golden section).
  double a = 1.1 * lambda_n_px(p), b = 1.35 * lambda_n_px(p);
  for (int it = 0; it < 100; ++it) {
    const double c = b - (b - a) / std::numbers::phi, d = a + (b - a) / std::numbers::phi;
    (psf.profile(c) < psf.profile(d) ? b : a) = (psf.profile(c) < psf.profile(d) ? d : c);
  }
  CHECK(0.5 * (a + b) == Approx(r0).epsilon(1e-6));
  CHECK(1.22 * lambda_n_px(p) == Approx(r0).epsilon(1e-3));
}

TEST_CASE("Airy encircled energy at the first dark ring is 0.838 and matches the integrated profile",
          "[optics][airy]") {
  AiryParams p = wide_airy();
  AiryPsf psf(p);
  const double r0 = p.first_zero_px();
  CHECK(psf.encircled_energy(r0) == Approx(0.8378).margin(1e-4));  // Born & Wolf: 83.8 %
  // Second and third dark rings: 91.0 % and 93.8 % (Born & Wolf sec. 8.5.2).
  CHECK(psf.encircled_energy(7.0155866698 / p.v_per_px()) == Approx(0.910).margin(1e-3));
  CHECK(psf.encircled_energy(10.1734681351 / p.v_per_px()) == Approx(0.938).margin(1e-3));
  // Rayleigh's closed form against a direct radial integral of the profile.
  for (double r : {0.3, r0, 5.0, 40.0}) {
    const double num = integrate_gl([&](double x) { return 2 * std::numbers::pi * x * psf.profile(x); }, 0.0,
                                    r, 16, 64);
    CHECK(psf.encircled_energy(r) == Approx(num).epsilon(1e-11));
  }
}

TEST_CASE("Obscured Airy has unit flux: Mahajan's encircled energy matches the integrated profile",
          "[optics][airy]") {
  AiryParams p = wide_airy();
  p.obscuration = 0.4;
  AiryPsf psf(p);
  for (double r : {0.5, 2.0, 7.3, 60.0}) {
    const double num = integrate_gl([&](double x) { return 2 * std::numbers::pi * x * psf.profile(x); }, 0.0,
                                    r, 16, 128);
    CHECK(psf.encircled_energy(r) == Approx(num).epsilon(1e-10));
  }
  // EE -> 1: the remaining tail is O(1/v) (1 - EE ~ 2/(pi v) for eps = 0).
  const double far = 2000.0;
  CHECK(1.0 - psf.encircled_energy(far) > 0);
  CHECK(1.0 - psf.encircled_energy(far) < 3.0 / (p.v_per_px() * far));
  // The obscuration moves light from the core into the rings: less energy inside the first ring.
  AiryPsf clear(wide_airy());
  CHECK(psf.encircled_energy(clear.params().first_zero_px()) < clear.encircled_energy(clear.params().first_zero_px()));
}

TEST_CASE("Airy best-fit Gaussian sigma is 0.42 lambda N", "[optics][airy]") {
  AiryParams p = wide_airy();
  AiryPsf psf(p);
  const double ln = lambda_n_px(p);
  // Least-squares fit of A exp(-r^2 / (2 s^2)) to the radial profile on [0, 12 lambda N]
  // (amplitude solved in closed form, s by golden section).
  auto cost = [&](double s) {
    double gg = 0, gp = 0, pp = 0;
    for (int i = 0; i <= 6000; ++i) {
      const double r = 12.0 * ln * i / 6000, g = std::exp(-r * r / (2 * s * s)), v = psf.profile(r);
      gg += g * g; gp += g * v; pp += v * v;
    }
    return pp - gp * gp / gg;
  };
  double a = 0.2 * ln, b = 0.8 * ln;
  for (int it = 0; it < 100; ++it) {
    const double c = b - (b - a) / std::numbers::phi, d = a + (b - a) / std::numbers::phi;
    if (cost(c) < cost(d)) b = d; else a = c;
  }
  const double fit = 0.5 * (a + b);
  CHECK(fit / ln == Approx(0.42).margin(0.005));
  CHECK(p.gaussian_sigma_px() == Approx(0.42 * ln).epsilon(1e-12));
}

TEST_CASE("Airy pixel integration matches brute-force quadrature of a resolved pattern", "[optics][airy]") {
  // Default knob {8, 2}: relative error < 1e-8; {16, 4}: < 1e-12.
  AiryPsf psf(wide_airy()), fine(wide_airy(), {16, 4});
  const double cx = 0.31, cy = -0.22;
  double worst_default = 0, worst_fine = 0;
  for (int y = -3; y <= 3; ++y)
    for (int x = -4; x <= 4; ++x) {
      const Rect r = pixel_rect(x, y, cx, cy, {});
      const double ref = optics_test::integrate_2d([&](double u, double v) { return psf.density(u, v); },
                                                   r.x0, r.x1, r.y0, r.y1, 32, 8);
      worst_default = std::max(worst_default, std::abs(psf.integrate(r) / ref - 1));
      worst_fine = std::max(worst_fine, std::abs(fine.integrate(r) / ref - 1));
    }
  CHECK(worst_default < 1e-8);
  CHECK(worst_fine < 1e-12);
}

TEST_CASE("Airy pixel integration is exact for a core much narrower than a pixel", "[optics][airy]") {
  // Seed-sensor optics: first dark ring at 0.14 px. For a star at a pixel centre,
  // pixel flux = (8 / 2 pi) integral_0^{pi/4} EE(0.5 / cos t) dt, from the closed-form EE.
  AiryParams p;
  AiryPsf psf(p);
  REQUIRE(p.first_zero_px() < 0.2);
  const double ref = 8.0 / (2 * std::numbers::pi) *
                     integrate_gl([&](double t) { return psf.encircled_energy(0.5 / std::cos(t)); }, 0.0,
                                  std::numbers::pi / 4, 32, 64);
  CHECK(psf.integrate({-0.5, 0.5, -0.5, 0.5}) == Approx(ref).epsilon(1e-9));
  // The whole grid: between the circles inscribed in and circumscribing the window.
  const auto g = render(psf, 100.0, 100.0, 10);
  CHECK(g.sum() > psf.encircled_energy(10.5));
  CHECK(g.sum() < psf.encircled_energy(10.5 * std::numbers::sqrt2));
  // The quadrature knob converges.
  const Rect r = pixel_rect(3, 1, 0.2, 0.1, {});
  AiryPsf coarse(p, {3, 1}), fine(p, {24, 8});
  const double err_coarse = std::abs(coarse.integrate(r) - fine.integrate(r));
  const double err_default = std::abs(psf.integrate(r) - fine.integrate(r));
  CHECK(err_default < 1e-10 * fine.integrate(r));
  CHECK(err_coarse > err_default);
}

TEST_CASE("Airy radius(eps) is capped at max(32 px, 20 dark-ring radii)", "[optics][airy]") {
  AiryParams p;
  AiryPsf psf(p);
  CHECK(psf.max_radius_px() == 32.0);
  CHECK(psf.radius(1e-9) == 32.0);
  const double r = psf.radius(0.01);
  CHECK(r < 32.0);
  CHECK(1.0 - psf.encircled_energy(r) == Approx(0.01).epsilon(1e-6));
  AiryPsf wide(wide_airy());
  CHECK(wide.max_radius_px() == Approx(20 * wide_airy().first_zero_px()).epsilon(1e-12));
}

TEST_CASE("Airy parameters out of range are ParamErrors naming the key", "[optics][airy][params]") {
  using optics_test::param_error_key;
  auto with = [](auto f) { AiryParams p; f(p); return [p] { AiryPsf psf(p); }; };
  CHECK(param_error_key(with([](AiryParams& p) { p.obscuration = 1.0; })) == "obscuration");
  CHECK(param_error_key(with([](AiryParams& p) { p.obscuration = -0.1; })) == "obscuration");
  CHECK(param_error_key(with([](AiryParams& p) { p.aperture_m = 0; })) == "aperture_m");
  CHECK(param_error_key(with([](AiryParams& p) { p.wavelength_m = -1; })) == "wavelength_m");
  CHECK(param_error_key(with([](AiryParams& p) { p.focal_length_m = NAN; })) == "focal_length_m");
  CHECK(param_error_key(with([](AiryParams& p) { p.pixel_pitch_m = 0; })) == "pixel_pitch_m");
}
