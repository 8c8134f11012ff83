// Field aberrations on any base PSF (optics/field_stretch.h): a stretched
// Gaussian is field.h's elliptical Gaussian exactly; every field PSF keeps unit
// flux and its light centroid; an Airy pattern's first dark ring moves out
// with the radial stretch; an elliptical Gaussian's covariance grows by the
// field's.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>

#include "starsim/optics/airy.h"
#include "starsim/optics/field.h"
#include "starsim/optics/field_stretch.h"
#include "starsim/optics/gaussian.h"

using namespace starsim::optics;

namespace {

FieldPsfParams aberrated() {
  FieldPsfParams f;
  f.curvature_px_per_deg2 = 0.004;
  f.astigmatism_px_per_deg2 = 0.008;
  f.coma_px_per_deg = 0.05;
  return f;
}

// Flux and first moments by a midpoint sum on a fine grid over +-R px.
struct Moments {
  double flux = 0, mx = 0, my = 0, vxx = 0, vyy = 0, vxy = 0;
};
Moments moments(const Psf& p, double R, double h = 0.02) {
  Moments m;
  for (double y = -R + h / 2; y < R; y += h)
    for (double x = -R + h / 2; x < R; x += h) {
      const double d = p.density(x, y) * h * h;
      m.flux += d, m.mx += d * x, m.my += d * y, m.vxx += d * x * x, m.vyy += d * y * y, m.vxy += d * x * y;
    }
  return m;
}

}  // namespace

TEST_CASE("a stretched circular Gaussian is field.h's elliptical Gaussian with its comatic lobe, density for density",
          "[optics][field]") {
  FieldPsfParams f = aberrated();
  f.base_sigma_px = 0.6;
  const auto base = std::make_shared<GaussianPsf>(GaussianParams::circular(0.6));
  for (auto [fx, fy] : {std::pair{8.0, 0.0}, std::pair{-5.0, 6.0}, std::pair{3.0, -9.0}}) {
    const PsfPtr stretched = field_psf_at(f, PsfPtr(base), fx, fy);
    const PsfPtr exact = FieldPsfModel(f).at(fx, fy);
    REQUIRE(dynamic_cast<const StretchedPsf*>(stretched.get()) != nullptr);
    for (double y = -2.0; y <= 2.0; y += 0.37)
      for (double x = -2.0; x <= 2.0; x += 0.41)
        CHECK(stretched->density(x, y) == Approx(exact->density(x, y)).epsilon(1e-11).margin(1e-14));
  }
  CHECK(gaussian_equivalent_sigma(*base) == Approx(0.6).epsilon(1e-12));
}

TEST_CASE("an aberrated Airy PSF keeps unit flux and its light centroid, and its first dark ring moves out radially",
          "[optics][field]") {
  AiryParams a;
  a.aperture_m = 0.01;  // f/3.556 at 550 nm, 5.5 um pixels: first dark ring at 1.22 lambda N = 0.434 px
  const auto airy = std::make_shared<AiryPsf>(a);
  FieldPsfParams f = aberrated();
  f.coma_px_per_deg = 0.0;
  const double fx = 8.0, fy = 0.0;  // radial direction = +x
  const PsfPtr p = field_psf_at(f, PsfPtr(airy), fx, fy);
  const auto* s = dynamic_cast<const StretchedPsf*>(p.get());
  REQUIRE(s != nullptr);
  const double sb = gaussian_equivalent_sigma(*airy);
  CHECK(sb == Approx(1.029 * 550e-9 * a.f_number() / 5.5e-6 / kFwhmPerSigma).epsilon(2e-3));  // FWHM 1.029 lambda N
  const double H2 = 64.0, c = 0.004 * H2, as = 0.008 * H2;
  CHECK(s->components()[0].scale_radial == Approx(std::sqrt(sb * sb + c * c + as * as) / sb));
  CHECK(s->components()[0].scale_tangential == Approx(std::sqrt(sb * sb + c * c) / sb));
  // First zero of the Airy profile: 1.2197 lambda N, stretched by s_r along x and s_t along y.
  const double r0 = 1.2197 * 550e-9 * a.f_number() / 5.5e-6;
  CHECK(p->density(r0 * s->components()[0].scale_radial, 0.0) < 1e-6 * p->density(0, 0));
  CHECK(p->density(0.0, r0 * s->components()[0].scale_tangential) < 1e-6 * p->density(0, 0));
  // Flux: the stretched square +-R holds what the base holds in +-R / s_r x +-R / s_t (the Jacobian).
  const double R = 6.0, sr = s->components()[0].scale_radial, st = s->components()[0].scale_tangential;
  const Moments m0 = moments(*p, R);
  CHECK(m0.flux == Approx(airy->integrate({-R / sr, R / sr, -R / st, R / st})).epsilon(2e-3));
  // With coma the light centroid stays at the origin (to the truncated Airy tail beyond 6 px).
  const PsfPtr pc = field_psf_at(aberrated(), PsfPtr(airy), fx, fy);
  const Moments m = moments(*pc, R);
  CHECK(std::abs(m.mx / m.flux) < 2e-3);
  CHECK(std::abs(m.my) < 1e-9);
  // On axis the base itself.
  CHECK(field_psf_at(aberrated(), PsfPtr(airy), 0.0, 0.0).get() == airy.get());
}

TEST_CASE("an elliptical Gaussian's covariance grows by the field's, exactly, and it stays centred", "[optics][field]") {
  FieldPsfParams f = aberrated();
  f.coma_px_per_deg = 0.0;
  const GaussianParams base{0.5, 0.3, 30.0};
  const double fx = 4.0, fy = 4.0;
  const PsfPtr p = field_psf_at(f, base, fx, fy);
  const Moments m = moments(*p, 6.0, 0.01);
  const double H = field_height_deg(fx, fy), az = field_azimuth_rad(fx, fy);
  const double c = 0.004 * H * H, a = 0.008 * H * H, t = 30.0 * M_PI / 180;
  const double vxx = std::pow(std::cos(t) * 0.5, 2) + std::pow(std::sin(t) * 0.3, 2) +
                     std::pow(std::cos(az), 2) * (c * c + a * a) + std::pow(std::sin(az), 2) * c * c;
  const double vxy = std::cos(t) * std::sin(t) * (0.25 - 0.09) + std::cos(az) * std::sin(az) * (a * a);
  CHECK(m.flux == Approx(1.0).epsilon(1e-6));
  CHECK(m.vxx == Approx(vxx).epsilon(1e-5));
  CHECK(m.vxy == Approx(vxy).epsilon(1e-5));
  CHECK(std::abs(m.mx) < 1e-9);
  // With coma the light centroid still sits at the origin.
  const Moments mc = moments(*field_psf_at(aberrated(), base, fx, fy), 6.0, 0.01);
  CHECK(std::abs(mc.mx) < 1e-9);
  CHECK(std::abs(mc.my) < 1e-9);
}
