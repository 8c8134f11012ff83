#include <catch2/catch.hpp>
#include <cmath>

#include "optics_test_util.h"
#include "starsim/optics/photometry.h"

using namespace starsim::optics;

TEST_CASE("Photometry: D = 30 mm, tau 0.8, QE 0.5, 0.1 s, m = 6 gives about 990 electrons", "[optics][photometry]") {
  PhotometryParams p;
  p.aperture_m = 0.03;
  p.transmission = 0.8;
  p.qe = 0.5;
  Photometry ph(p);
  // 8.8e9 * 10^-2.4 * (pi 0.03^2 / 4) * 0.8 * 0.5 * 0.1 = 990.5 (hand computation).
  CHECK(ph.electrons(6.0, 0.1) == Approx(990.5).epsilon(1e-4));
  CHECK(ph.photons(6.0, 0.1) == Approx(990.5 / 0.5).epsilon(1e-4));
}

TEST_CASE("Photometry follows Pogson's scale and inverts", "[optics][photometry]") {
  Photometry ph(PhotometryParams{});
  CHECK(ph.electrons(1.0, 1.0) / ph.electrons(6.0, 1.0) == Approx(100.0).epsilon(1e-13));
  CHECK(ph.electrons(3.0, 0.2) == Approx(2 * ph.electrons(3.0, 0.1)).epsilon(1e-15));
  for (double m : {-1.0, 2.5, 7.3})
    CHECK(ph.magnitude(ph.electrons(m, 0.05), 0.05) == Approx(m).epsilon(1e-13));
  PhotometryParams wide;
  wide.aperture_m = 0.06;
  CHECK(Photometry(wide).electrons(5, 1) == Approx(4 * ph.electrons(5, 1)).epsilon(1e-14));
}

TEST_CASE("Photometry parameters out of range are ParamErrors naming the key", "[optics][photometry][params]") {
  using optics_test::param_error_key;
  auto with = [](auto f) { PhotometryParams p; f(p); return [p] { Photometry x(p); }; };
  CHECK(param_error_key(with([](PhotometryParams& p) { p.qe = 1.2; })) == "qe");
  CHECK(param_error_key(with([](PhotometryParams& p) { p.transmission = 0; })) == "transmission");
  CHECK(param_error_key(with([](PhotometryParams& p) { p.aperture_m = -0.01; })) == "aperture_m");
  CHECK(param_error_key(with([](PhotometryParams& p) { p.zero_point_photons_per_s_m2 = 0; })) ==
        "zero_point_photons_per_s_m2");
  CHECK(param_error_key(with([](PhotometryParams& p) { p.band_factor = -1; })) == "band_factor");
  Photometry ph(PhotometryParams{});
  CHECK(param_error_key([&] { ph.electrons(5, -1); }) == "exposure_s");
}
