#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/field.h"
#include "starsim/optics/gaussian_mixture.h"

using namespace starsim::optics;
using optics_test::render;

namespace {

FieldPsfParams aberrated() {
  FieldPsfParams p;
  p.base_sigma_px = 0.8;
  p.curvature_px_per_deg2 = 0.004;   // +0.26 px (quadrature) at 8 deg
  p.astigmatism_px_per_deg2 = 0.01;  // +0.64 px radially at 8 deg
  p.coma_px_per_deg = 0.05;          // lobe 0.4 px outward at 8 deg
  p.coma_fraction = 0.3;
  p.coma_sigma_factor = 1.5;
  return p;
}

// Moments of a PSF's density over [-L, L]^2 by quadrature: sum of x^i y^j p.
double moment(const Psf& psf, int i, int j, double L = 12.0) {
  return optics_test::integrate_2d(
      [&](double x, double y) { return std::pow(x, i) * std::pow(y, j) * psf.density(x, y); }, -L, L, -L, L, 16, 24);
}

}  // namespace

TEST_CASE("Field PSF reduces exactly to the base PSF on axis", "[optics][field]") {
  FieldPsfModel model(aberrated());
  const PsfPtr psf = model.at(0.0, 0.0);
  GaussianPsf base(GaussianParams::circular(0.8));
  const auto a = render(*psf, 12.3, 8.7, 6), b = render(base, 12.3, 8.7, 6);
  for (std::size_t i = 0; i < a.v.size(); ++i) CHECK(a.v[i] == b.v[i]);
  const FieldPsfShape s = model.shape(0.0, 0.0);
  CHECK(s.sigma_radial_px == 0.8);
  CHECK(s.sigma_tangential_px == 0.8);
  CHECK(s.coma_fraction == 0.0);
}

TEST_CASE("Field PSF is continuous in field height: just off axis it is the base PSF", "[optics][field]") {
  FieldPsfModel model(aberrated());
  GaussianPsf base(GaussianParams::circular(0.8));
  const auto b = render(base, 12.3, 8.7, 6);
  double prev = 0;
  for (const double H : {1e-4, 1e-3, 1e-2}) {
    const auto a = render(*model.at(H, 0.0), 12.3, 8.7, 6);
    double diff = 0;
    for (std::size_t i = 0; i < a.v.size(); ++i) diff = std::max(diff, std::abs(a.v[i] - b.v[i]));
    INFO("H " << H << " deg: max pixel difference " << diff);
    CHECK(diff < 50 * H);  // O(H): no jump at H = 0
    CHECK(diff >= prev);
    prev = diff;
  }
}

TEST_CASE("A star at 8 deg field angle is imaged differently from one on axis", "[optics][field]") {
  FieldPsfModel model(aberrated());
  const PsfPtr centre = model.at(0.0, 0.0), edge = model.at(8.0, 0.0);
  const auto a = render(*centre, 20.4, 20.6, 8), b = render(*edge, 20.4, 20.6, 8);
  double diff = 0;
  for (std::size_t i = 0; i < a.v.size(); ++i) diff += std::abs(a.v[i] - b.v[i]);
  CHECK(diff > 0.1);  // total variation distance of the two pixel distributions (x2)
  CHECK(b.sum() == Approx(1.0).margin(1e-9));
  const FieldPsfShape s = model.shape(8.0, 0.0);
  CHECK(s.field_height_deg == Approx(8.0).epsilon(1e-12));
  CHECK(s.sigma_tangential_px == Approx(std::sqrt(0.64 + std::pow(0.004 * 64, 2))).epsilon(1e-12));
  CHECK(s.sigma_radial_px == Approx(std::sqrt(0.64 + std::pow(0.004 * 64, 2) + std::pow(0.01 * 64, 2))).epsilon(1e-12));
  CHECK(s.coma_separation_px == Approx(0.4).epsilon(1e-12));
  // Elongated along the radial direction (x for a star at (8, 0) deg).
  CHECK(moment(*edge, 2, 0) > 1.3 * moment(*edge, 0, 2));
}

TEST_CASE("Field PSF keeps its light centroid at the origin while coma skews it outward", "[optics][field]") {
  FieldPsfModel model(aberrated());
  for (auto [fx, fy] : {std::pair{8.0, 0.0}, std::pair{-5.0, 6.0}, std::pair{0.0, -8.0}}) {
    const PsfPtr psf = model.at(fx, fy);
    INFO("field " << fx << ", " << fy);
    CHECK(moment(*psf, 0, 0) == Approx(1.0).margin(1e-10));
    CHECK(std::abs(moment(*psf, 1, 0)) < 1e-10);
    CHECK(std::abs(moment(*psf, 0, 1)) < 1e-10);
    // Third moment along the radial direction e has the sign of coma_px_per_deg (lobe outward).
    const double az = field_azimuth_rad(fx, fy), ex = std::cos(az), ey = std::sin(az);
    const double m3 = ex * ex * ex * moment(*psf, 3, 0) + 3 * ex * ex * ey * moment(*psf, 2, 1) +
                      3 * ex * ey * ey * moment(*psf, 1, 2) + ey * ey * ey * moment(*psf, 0, 3);
    CHECK(m3 > 1e-3);
  }
  FieldPsfParams inward = aberrated();
  inward.coma_px_per_deg = -0.05;
  CHECK(moment(*FieldPsfModel(inward).at(8.0, 0.0), 3, 0) < -1e-3);
}

TEST_CASE("Field PSF follows the radial direction of the star's azimuth", "[optics][field]") {
  FieldPsfParams p = aberrated();
  p.coma_px_per_deg = 0;  // pure astigmatism + curvature
  FieldPsfModel model(p);
  const PsfPtr along_y = model.at(0.0, 8.0);
  CHECK(moment(*along_y, 0, 2) > 1.3 * moment(*along_y, 2, 0));
  // At 45 deg azimuth the ellipse is diagonal: positive x-y covariance, equal marginals.
  const PsfPtr diag = model.at(5.0, 5.0);
  CHECK(moment(*diag, 1, 1) > 0.1);
  CHECK(moment(*diag, 2, 0) == Approx(moment(*diag, 0, 2)).epsilon(1e-9));
  // Symmetric under the field symmetry: star at (-f, 0) is the mirror image of (f, 0).
  FieldPsfModel full(aberrated());
  const auto a = render(*full.at(6.0, 0.0), 10.0, 10.0, 5), b = render(*full.at(-6.0, 0.0), 10.0, 10.0, 5);
  for (int y = 5; y <= 15; ++y)
    for (int x = 5; x <= 15; ++x) CHECK(a.at(x, y) == Approx(b.at(20 - x, y)).epsilon(1e-10).margin(1e-16));
}

TEST_CASE("Field PSF parameters out of range are ParamErrors naming the key", "[optics][field][params]") {
  using optics_test::param_error_key;
  auto with = [](auto f) { FieldPsfParams p; f(p); return [p] { FieldPsfModel m(p); }; };
  CHECK(param_error_key(with([](FieldPsfParams& p) { p.base_sigma_px = 0; })) == "base_sigma_px");
  CHECK(param_error_key(with([](FieldPsfParams& p) { p.coma_fraction = 1.0; })) == "coma_fraction");
  CHECK(param_error_key(with([](FieldPsfParams& p) { p.coma_sigma_factor = -1; })) == "coma_sigma_factor");
  CHECK(param_error_key(with([](FieldPsfParams& p) { p.astigmatism_px_per_deg2 = NAN; })) == "astigmatism_px_per_deg2");
  CHECK(param_error_key([] { GaussianMixturePsf({{0.0, 0, 0, {}}}); }) == "weight");
}
