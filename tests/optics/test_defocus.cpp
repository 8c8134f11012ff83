#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/defocus.h"

using namespace starsim::optics;
using optics_test::render;

namespace {

// <r^2> = integral r^2 p(r) 2 pi r dr of a radial PSF, by quadrature of its profile.
double second_moment_r2(const RadialPsf& psf, double rmax) {
  return integrate_gl([&](double r) { return 2 * std::numbers::pi * r * r * r * psf.profile(r); }, 0.0, rmax, 16,
                      400);
}

// The textbook form for a Gaussian core (Bessel I0), valid while r rho / sigma^2 stays moderate.
double defocus_i0_ref(double r, double R, double s) {
  return integrate_gl(
             [&](double rho) {
               return rho / (s * s) * std::exp(-(r * r + rho * rho) / (2 * s * s)) *
                      std::cyl_bessel_i(0.0, r * rho / (s * s));
             },
             0.0, R, 20, 64) /
         (std::numbers::pi * R * R);
}

}  // namespace

TEST_CASE("Defocus PSF with a Gaussian core has unit flux", "[optics][defocus]") {
  for (double d : {0.5, 3.0, 8.0}) {
    DefocusPsf psf({d}, GaussianParams::circular(0.4));
    INFO("blur diameter " << d);
    CHECK(psf.raw_flux() == Approx(1.0).margin(1e-7));  // the convolution before renormalisation
    CHECK(psf.encircled_energy(psf.max_radius_px()) == Approx(1.0).margin(1e-14));
    const auto g = render(psf, 40.3, 40.7, int(std::ceil(psf.radius(1e-12))) + 1);
    CHECK(g.sum() == Approx(1.0).margin(1e-9));
  }
}

TEST_CASE("Defocus PSF second moment is sigma^2 + R^2/4 for a Gaussian core", "[optics][defocus]") {
  // Variances add under convolution; a uniform disc of radius R has <x^2> = R^2/4.
  for (double d : {1.0, 4.0}) {
    const double s = 0.6, R = 0.5 * d;
    DefocusPsf psf({d}, GaussianParams::circular(s));
    const double x2 = 0.5 * second_moment_r2(psf, psf.max_radius_px());
    CHECK(x2 == Approx(s * s + R * R / 4).epsilon(1e-7));
    // The same through density() over the plane.
    const double L = psf.max_radius_px();
    const double x2d = optics_test::integrate_2d([&](double x, double y) { return x * x * psf.density(x, y); }, -L,
                                                 L, -L, L, 12, 48);
    CHECK(x2d == Approx(s * s + R * R / 4).epsilon(1e-6));
  }
}

TEST_CASE("Defocus profile matches the Bessel-I0 convolution formula for a Gaussian core", "[optics][defocus]") {
  const double s = 0.5, d = 4.0, R = 2.0;
  DefocusPsf psf({d}, GaussianParams::circular(s));
  for (double r : {0.0, 0.7, 1.5, 1.9, 2.0, 2.1, 2.6, 3.5}) {
    INFO("r = " << r);
    CHECK(psf.profile(r) == Approx(defocus_i0_ref(r, R, s)).epsilon(1e-6));
  }
  // Inside the disc, far from its edge, the density is flat at 1 / (pi R^2).
  DefocusPsf sharp({10.0}, GaussianParams::circular(0.1));
  CHECK(sharp.profile(1.0) == Approx(1.0 / (std::numbers::pi * 25.0)).epsilon(1e-9));
}

TEST_CASE("Zero defocus reduces to the core PSF", "[optics][defocus]") {
  DefocusPsf psf({0.0}, GaussianParams::circular(0.8));
  GaussianPsf g(GaussianParams::circular(0.8));
  for (double r : {0.0, 0.3, 1.1, 2.5, 4.0})
    CHECK(psf.profile(r) == Approx(g.density(r, 0)).epsilon(1e-8));
  const auto a = render(psf, 5.2, 5.9, 4), b = render(g, 5.2, 5.9, 4);
  // Tabulated profile: relative 1e-7 in the core, absolute 1e-13 in the far tail.
  for (std::size_t i = 0; i < a.v.size(); ++i) CHECK(a.v[i] == Approx(b.v[i]).epsilon(1e-7).margin(1e-13));
}

TEST_CASE("Blur diameter is defocus distance over f-number", "[optics][defocus]") {
  // dz = 0.1 mm at N = 1.2 with 5.5 um pixels: 83.3 um = 15.15 px.
  CHECK(DefocusParams::blur_diameter_px_from_defocus(1e-4, 1.2, 5.5e-6) == Approx(1e-4 / 1.2 / 5.5e-6).epsilon(1e-15));
  CHECK(DefocusParams::blur_diameter_px_from_defocus(-1e-4, 1.2, 5.5e-6) == Approx(15.1515151515).epsilon(1e-10));
}

TEST_CASE("Defocused Airy core: unit flux, flat top at EE_airy(R) / (pi R^2)", "[optics][defocus]") {
  AiryParams a;  // seed-like optics, first dark ring 0.14 px
  const auto t0 = std::chrono::steady_clock::now();
  DefocusPsf psf({3.0}, a);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(build_s < 2.0);
  AiryPsf core(a);
  CHECK(psf.raw_flux() == Approx(1.0).margin(1e-6));
  CHECK(psf.profile(0.0) == Approx(core.encircled_energy(1.5) / (std::numbers::pi * 2.25)).epsilon(1e-6));
  // Far outside the disc the profile approaches the core's r^-3 tail (ring-averaged).
  const double r = 20.0;
  const double core_avg = integrate_gl([&](double x) { return core.profile(x); }, r - 1, r + 1, 16, 64) / 2;
  CHECK(psf.profile(r) == Approx(core_avg).epsilon(0.05));
  const auto g = render(psf, 30.5, 30.5, 12);
  CHECK(g.sum() > psf.encircled_energy(12.5));
  CHECK(g.sum() < psf.encircled_energy(12.5 * std::numbers::sqrt2));
  // Beyond the table (R + sqrt2 * 32 + 1 px) the r^-3 tail continues: EE is continuous
  // there and tends to 1 like the Airy core's 1 - EE ~ 2 / (pi k r).
  const double T = 1.5 + std::numbers::sqrt2 * 32 + 1, d = 1e-3;
  const double slope = 2 * std::numbers::pi * T * psf.profile(T);
  CHECK(psf.encircled_energy(T + d) - psf.encircled_energy(T - d) == Approx(2 * d * slope).epsilon(0.05));
  CHECK(1 - psf.encircled_energy(1e4) == Approx(2 / (std::numbers::pi * a.v_per_px() * 1e4)).epsilon(0.01));
}

TEST_CASE("Defocus profile table converges as table_samples_per_scale grows", "[optics][defocus]") {
  const DefocusParams p{3.0};
  const auto core = GaussianParams::circular(0.3);
  DefocusPsf ref(p, core, {{8, 2}, 256});
  auto err = [&](int spp) {
    DefocusPsf d(p, core, {{8, 2}, spp});
    double w = 0;
    for (double r = 0; r < 5; r += 0.0123) w = std::max(w, std::abs(d.profile(r) - ref.profile(r)));
    return w / ref.profile(0);
  };
  const double e8 = err(8), e32 = err(32);
  CHECK(e8 > 1e-8);
  CHECK(e32 < 2e-9);  // default: limited by the convolution quadrature, not the table
  CHECK(e32 < e8 / 10);
}

TEST_CASE("Defocus parameters out of range are ParamErrors naming the key", "[optics][defocus][params]") {
  using optics_test::param_error_key;
  CHECK(param_error_key([] { DefocusPsf({-1.0}, GaussianParams::circular(1)); }) == "blur_diameter_px");
  CHECK(param_error_key([] { DefocusPsf({2.0}, GaussianParams{1.0, 1.5, 0}); }) == "sigma_y_px");
  CHECK(param_error_key([] { DefocusPsf({2.0}, GaussianParams::circular(-1)); }) == "sigma_x_px");
  CHECK(param_error_key([] { DefocusPsf({2.0}, GaussianParams::circular(1), {{8, 2}, 1}); }) ==
        "table_samples_per_scale");
}
