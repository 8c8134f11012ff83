#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/gaussian.h"

using namespace starsim::optics;
using optics_test::render;

namespace {

// Closed form in extended precision (x87 long double, erfcl): P(a < X < b), X ~ N(0, s^2).
long double interval_ref(long double a, long double b, long double s) {
  const long double k = 1.0L / (std::sqrt(2.0L) * s), ta = a * k, tb = b * k;
  if (ta >= 0) return 0.5L * (erfcl(ta) - erfcl(tb));
  if (tb <= 0) return 0.5L * (erfcl(-tb) - erfcl(-ta));
  return 0.5L * (erfl(tb) - erfl(ta));
}

}  // namespace

TEST_CASE("Gaussian pixel integrals equal the closed form to relative 1e-12, far tails included",
          "[optics][gaussian]") {
  for (double sigma : {0.3, 1.0, 2.5}) {
    for (double ang : {0.0, 90.0}) {
      const double sx = sigma, sy = 0.7 * sigma;
      GaussianPsf psf({sx, sy, ang});
      REQUIRE(psf.axis_aligned());
      const double cx = 10.37, cy = 20.81;
      const int half = int(std::ceil(30 * sigma));  // out to ~30 sigma: values down to 1e-190
      const auto g = render(psf, cx, cy, half);
      const double ax = ang == 0 ? sx : sy, ay = ang == 0 ? sy : sx;
      double worst = 0;
      int checked = 0;
      for (int y = g.y0; y < g.y0 + g.h; ++y)
        for (int x = g.x0; x < g.x0 + g.w; ++x) {
          const long double ref = interval_ref(x - 0.5L - cx, x + 0.5L - cx, ax) *
                                  interval_ref(y - 0.5L - cy, y + 0.5L - cy, ay);
          if (ref < 1e-290L) continue;  // double underflow region
          worst = std::max(worst, double(std::abs((g.at(x, y) - ref) / ref)));
          ++checked;
        }
      INFO("sigma " << sigma << " angle " << ang << " pixels " << checked);
      CHECK(checked > 100);
      CHECK(worst < 1e-12);
    }
  }
}

TEST_CASE("Gaussian pixel integrals agree with an independent quadrature of the density", "[optics][gaussian]") {
  GaussianPsf psf({0.8, 1.3, 0.0});
  const double cx = 3.2, cy = -1.45;
  for (int y = -6; y <= 6; y += 3)
    for (int x = -6; x <= 6; x += 2) {
      const Rect r = pixel_rect(x, y, cx, cy, {});
      const double ref = optics_test::integrate_2d([&](double u, double v) { return psf.density(u, v); },
                                                   r.x0, r.x1, r.y0, r.y1, 20, 4);
      CHECK(psf.integrate(r) == Approx(ref).epsilon(1e-12));
    }
}

TEST_CASE("Gaussian flux over a large window is conserved to 1e-9, also with a fill-factor aperture",
          "[optics][gaussian]") {
  GaussianPsf psf({1.0, 1.6, 0.0});
  const double cx = 50.41, cy = 49.77;
  CHECK(render(psf, cx, cy, 20).sum() == Approx(1.0).margin(1e-9));
  // Seed-like pixel: insensitive strip on the left (x fill 0.7), y fill 0.9.
  const PixelAperture ap{-0.2, 0.5, -0.45, 0.45};
  const auto g = render(psf, cx, cy, 20, ap);
  long double sx = 0, sy = 0;
  for (int i = g.x0; i < g.x0 + g.w; ++i) sx += interval_ref(i + ap.x_lo - cx, i + ap.x_hi - cx, 1.0L);
  for (int j = g.y0; j < g.y0 + g.h; ++j) sy += interval_ref(j + ap.y_lo - cy, j + ap.y_hi - cy, 1.6L);
  CHECK(g.sum() == Approx(double(sx * sy)).epsilon(1e-12));
  // Poisson summation: sum over pixels of the aperture integral = fill area up to exp(-2 pi^2 sigma^2) terms.
  CHECK(g.sum() == Approx(ap.area()).margin(1e-7));
}

TEST_CASE("Gaussian integrate_grid equals per-pixel integrate for aligned and rotated ellipses",
          "[optics][gaussian]") {
  for (const PixelAperture& ap : {PixelAperture{-0.4, 0.45, -0.5, 0.3}, PixelAperture{}})
  for (const GaussianParams& p : {GaussianParams{0.9, 0.5, 0.0}, GaussianParams{0.9, 0.5, 33.0}}) {
    GaussianPsf psf(p);
    const auto g = render(psf, 7.3, 4.6, 5, ap);
    for (int y = g.y0; y < g.y0 + g.h; ++y)
      for (int x = g.x0; x < g.x0 + g.w; ++x)
        CHECK(g.at(x, y) == Approx(psf.integrate(pixel_rect(x, y, 7.3, 4.6, ap))).epsilon(1e-14).margin(1e-300));
  }
}

TEST_CASE("Rotated Gaussian quadrature matches a fine 2-D reference and conserves flux", "[optics][gaussian]") {
  const GaussianParams p{1.5, 0.6, 30.0};
  GaussianPsf psf(p);
  REQUIRE_FALSE(psf.axis_aligned());
  const double cx = 0.27, cy = -0.38;
  double worst = 0;
  for (int y = -4; y <= 4; ++y)
    for (int x = -5; x <= 5; ++x) {
      const Rect r = pixel_rect(x, y, cx, cy, {});
      const double ref = optics_test::integrate_2d([&](double u, double v) { return psf.density(u, v); },
                                                   r.x0, r.x1, r.y0, r.y1, 24, 8);
      worst = std::max(worst, std::abs(psf.integrate(r) - ref));
    }
  CHECK(worst < 1e-12);  // default knob {8, 2}
  // The knob: a coarse rule is visibly worse on a narrow rotated Gaussian.
  GaussianPsf narrow({0.5, 0.15, 45.0}, {2, 1}), narrow_fine({0.5, 0.15, 45.0}, {32, 8});
  const Rect r0 = pixel_rect(0, 0, 0.1, 0.2, {});
  const double coarse_err = std::abs(narrow.integrate(r0) - narrow_fine.integrate(r0));
  GaussianPsf narrow_default({0.5, 0.15, 45.0});
  const double default_err = std::abs(narrow_default.integrate(r0) - narrow_fine.integrate(r0));
  CHECK(coarse_err > 1e-6);
  CHECK(default_err < 1e-9);
  CHECK(render(psf, 30.4, 30.6, 14).sum() == Approx(1.0).margin(1e-9));
}

TEST_CASE("Gaussian rotated by 90 deg swaps the axes and a circular Gaussian ignores the angle", "[optics][gaussian]") {
  GaussianPsf a({1.2, 0.7, 0.0}), b({0.7, 1.2, 90.0}), c({0.9, 0.9, 37.0}), d({0.9, 0.9, 0.0});
  CHECK(b.axis_aligned());
  CHECK(c.axis_aligned());
  const auto ga = render(a, 3.3, 2.2, 4), gb = render(b, 3.3, 2.2, 4);
  const auto gc = render(c, 3.3, 2.2, 4), gd = render(d, 3.3, 2.2, 4);
  for (std::size_t i = 0; i < ga.v.size(); ++i) {
    CHECK(ga.v[i] == gb.v[i]);
    CHECK(gc.v[i] == gd.v[i]);
  }
  // Density of a rotated ellipse: along its first axis it falls with sigma_x.
  GaussianPsf r({2.0, 0.5, 30.0});
  const double c30 = std::cos(std::numbers::pi / 6), s30 = std::sin(std::numbers::pi / 6);
  CHECK(r.density(2.0 * c30, 2.0 * s30) / r.density(0, 0) == Approx(std::exp(-0.5)).epsilon(1e-14));
  CHECK(r.density(-0.5 * s30, 0.5 * c30) / r.density(0, 0) == Approx(std::exp(-0.5)).epsilon(1e-14));
}

TEST_CASE("Gaussian radius(eps) bounds the flux outside its square by eps", "[optics][gaussian]") {
  for (const GaussianParams& p : {GaussianParams{1.0, 1.0, 0.0}, GaussianParams{1.8, 0.6, 25.0}}) {
    GaussianPsf psf(p);
    for (double eps : {1e-3, 1e-6, 1e-9}) {
      const double R = psf.radius(eps);
      const double in = psf.integrate({-R, R, -R, R});
      CHECK(1.0 - in <= eps * (1 + 1e-6));  // the union bound is tight for a circular Gaussian
      CHECK(1.0 - in > eps / 20);  // and not wastefully large
    }
  }
}

TEST_CASE("FWHM helpers use FWHM = 2 sqrt(2 ln 2) sigma and bad sigma is a ParamError by key", "[optics][gaussian][params]") {
  CHECK(kFwhmPerSigma == Approx(2.0 * std::sqrt(2.0 * std::log(2.0))).epsilon(1e-15));
  const GaussianParams p = GaussianParams::from_fwhm(2.3548200450309493, 4.7096400900618986, 10);
  CHECK(p.sigma_x_px == Approx(1.0).epsilon(1e-15));
  CHECK(p.sigma_y_px == Approx(2.0).epsilon(1e-15));
  // The FWHM really is where the density halves.
  GaussianPsf g(GaussianParams::circular(1.3));
  CHECK(g.density(0.5 * GaussianParams::fwhm_from_sigma(1.3), 0) / g.density(0, 0) == Approx(0.5).epsilon(1e-14));
  using optics_test::param_error_key;
  CHECK(param_error_key([] { GaussianPsf({-1.0, 1.0, 0.0}); }) == "sigma_x_px");
  CHECK(param_error_key([] { GaussianPsf({1.0, 0.0, 0.0}); }) == "sigma_y_px");
  CHECK(param_error_key([] { GaussianPsf({1.0, 1.0, NAN}); }) == "angle_deg");
}
