#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/polychromatic.h"

using namespace starsim::optics;
using optics_test::render;

namespace {

// Planck photon radiance ratio between two wavelengths (independent form:
// B_lambda = 2 h c^2 / lambda^5 / (exp(hc / lambda k T) - 1), photons: / (h c / lambda)).
double photon_ratio(double l1, double l2, double T) {
  const double c2 = 6.62607015e-34 * 299792458.0 / 1.380649e-23;  // second radiation constant h c / k (m K)
  auto n = [&](double l) { return 1.0 / (std::pow(l, 4) * (std::exp(c2 / (l * T)) - 1.0)); };
  return n(l1) / n(l2);
}

AiryParams optics() {  // lambda N ~ 0.6 px at 550 nm: a resolved but compact spot
  AiryParams a;
  a.aperture_m = 0.01;
  a.focal_length_m = 0.05;
  a.pixel_pitch_m = 4.5e-6;
  return a;
}

}  // namespace

TEST_CASE("Polychromatic weights are blackbody photon counts times QE, normalised to 1", "[optics][polychromatic]") {
  PolychromaticParams p;
  p.temperature_K = 4000;
  p.wavelength_samples = 12;
  p.qe_curve = {{400e-9, 0.2}, {600e-9, 0.6}, {1000e-9, 0.1}};
  const auto s = spectral_samples(p);
  REQUIRE(s.size() == 12);
  double total = 0;
  for (const auto& x : s) total += x.weight;
  CHECK(total == Approx(1.0).epsilon(1e-14));
  CHECK(s[0].wavelength_m == Approx(425e-9).epsilon(1e-12));  // bin centres
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double expect = photon_ratio(s[i].wavelength_m, s[0].wavelength_m, p.temperature_K) *
                          interpolate_qe(p.qe_curve, s[i].wavelength_m) / interpolate_qe(p.qe_curve, s[0].wavelength_m);
    CHECK(s[i].weight / s[0].weight == Approx(expect).epsilon(1e-12));
  }
  // A hotter star is bluer: more weight at the short end.
  PolychromaticParams hot = p;
  hot.temperature_K = 10000;
  CHECK(spectral_samples(hot)[0].weight > s[0].weight);
}

TEST_CASE("QE curve is interpolated linearly and is zero outside its points", "[optics][polychromatic]") {
  const std::vector<QePoint> c{{400e-9, 0.2}, {600e-9, 0.6}, {1000e-9, 0.1}};
  CHECK(interpolate_qe(c, 500e-9) == Approx(0.4).epsilon(1e-14));
  CHECK(interpolate_qe(c, 800e-9) == Approx(0.35).epsilon(1e-14));
  CHECK(interpolate_qe(c, 600e-9) == Approx(0.6).epsilon(1e-14));
  CHECK(interpolate_qe(c, 399e-9) == 0.0);
  CHECK(interpolate_qe(c, 1001e-9) == 0.0);
  CHECK(interpolate_qe({}, 700e-9) == 1.0);
}

TEST_CASE("Polychromatic PSF has unit flux", "[optics][polychromatic]") {
  PolychromaticParams p;
  PolychromaticPsf psf(p, optics());
  double wsum = 0;
  for (const auto& s : psf.samples()) wsum += s.weight;
  CHECK(wsum == Approx(1.0).epsilon(1e-14));
  // The profile integrates to the weighted encircled energy, which tends to 1 (Airy tail ~ 1/r).
  for (double r : {0.5, 2.0, 10.0}) {
    const double num = integrate_gl([&](double x) { return 2 * std::numbers::pi * x * psf.profile(x); }, 0.0, r,
                                    16, 256);
    CHECK(num == Approx(psf.encircled_energy(r)).epsilon(1e-9));
  }
  CHECK(1.0 - psf.encircled_energy(1e4) < 1e-4);
  const auto g = render(psf, 50.2, 50.7, 15);
  CHECK(g.sum() > psf.encircled_energy(15.3));
  CHECK(g.sum() < psf.encircled_energy(15.3 * std::numbers::sqrt2));
}

TEST_CASE("Polychromatic PSF width lies between those of its extreme wavelengths", "[optics][polychromatic]") {
  PolychromaticParams p;
  p.wavelength_samples = 10;
  PolychromaticPsf psf(p, optics());
  AiryParams blue = optics(), red = optics();
  blue.wavelength_m = psf.samples().front().wavelength_m;
  red.wavelength_m = psf.samples().back().wavelength_m;
  const double r_blue = AiryPsf(blue).radius_enclosing(0.5), r_red = AiryPsf(red).radius_enclosing(0.5);
  const double r_poly = psf.radius_enclosing(0.5);
  CHECK(r_blue < r_poly);
  CHECK(r_poly < r_red);
  // Half-light radius of an Airy pattern scales with wavelength; the mixture sits near its mean.
  CHECK(r_red / r_blue == Approx(red.wavelength_m / blue.wavelength_m).epsilon(1e-6));
  AiryParams mean = optics();
  mean.wavelength_m = psf.mean_wavelength_m();
  CHECK(r_poly == Approx(AiryPsf(mean).radius_enclosing(0.5)).epsilon(0.1));
}

TEST_CASE("Defocused polychromatic PSF has unit flux and is wider than the focused one", "[optics][polychromatic]") {
  PolychromaticParams p;
  p.wavelength_samples = 6;
  PolychromaticPsf focused(p, optics()), blurred(p, optics(), DefocusParams{3.0});
  CHECK(blurred.encircled_energy(blurred.max_radius_px()) == Approx(focused.encircled_energy(focused.max_radius_px())).margin(2e-3));
  const double num = integrate_gl([&](double x) { return 2 * std::numbers::pi * x * blurred.profile(x); }, 0.0,
                                  10.0, 16, 256);
  CHECK(num == Approx(blurred.encircled_energy(10.0)).epsilon(1e-8));
  CHECK(blurred.radius_enclosing(0.5) > 2 * focused.radius_enclosing(0.5));
  // At the centre of the blur disc (R = 1.5 px) the density is sum_i w_i EE_i(R) / (pi R^2).
  double centre = 0;
  for (const auto& s : blurred.samples()) {
    AiryParams a = optics();
    a.wavelength_m = s.wavelength_m;
    centre += s.weight * AiryPsf(a).encircled_energy(1.5) / (std::numbers::pi * 1.5 * 1.5);
  }
  CHECK(blurred.profile(0.0) == Approx(centre).epsilon(1e-6));
}

TEST_CASE("Polychromatic parameters out of range are ParamErrors naming the key", "[optics][polychromatic][params]") {
  using optics_test::param_error_key;
  auto with = [](auto f) { PolychromaticParams p; f(p); return [p] { p.validate(); }; };
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.temperature_K = 0; })) == "temperature_K");
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.wavelength_min_m = -1; })) == "wavelength_min_m");
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.wavelength_max_m = 300e-9; })) == "wavelength_max_m");
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.wavelength_samples = 0; })) == "wavelength_samples");
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.qe_curve = {{500e-9, 0.5}, {450e-9, 0.5}}; })) == "qe_curve");
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.qe_curve = {{500e-9, 1.5}}; })) == "qe_curve");
  // A QE curve that does not overlap the band detects nothing.
  CHECK(param_error_key(with([](PolychromaticParams& p) { p.qe_curve = {{1100e-9, 0.5}, {1200e-9, 0.4}}; })) == "qe_curve");
}
