// Apparent places (sky/apparent.h): dates, proper motion and annual
// aberration against facts that do not depend on the implementation.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "starsim/sky/apparent.h"

using namespace starsim::sky;

namespace {
constexpr double kArcsec = std::numbers::pi / 180.0 / 3600.0;
double angle_between(const Vec3& a, const Vec3& b) {
  const Vec3 c{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  return std::atan2(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}
}  // namespace

TEST_CASE("J2000.0 is 2000-01-01T12:00:00 and dates round-trip to the millisecond", "[sky][apparent]") {
  CHECK(parse_iso_datetime("2000-01-01T12:00:00") == kJ2000Jd);
  CHECK(parse_iso_datetime("1858-11-17T00:00:00Z") == 2400000.5);  // MJD 0
  for (const char* t : {"2026-12-21T19:59:59.950", "2024-02-29T23:59:59.999", "1999-12-31T00:00:00.000"})
    CHECK(format_iso_datetime(parse_iso_datetime(t)) == t);
  CHECK_THROWS_AS(parse_iso_datetime("2023-02-29T00:00:00"), std::invalid_argument);
  CHECK_THROWS_AS(parse_iso_datetime("2023-01-01 00:00:00"), std::invalid_argument);
  CHECK_THROWS_AS(parse_iso_datetime("2023-01-01T24:00:00"), std::invalid_argument);
}

TEST_CASE("proper motion moves a star by mu dt along the sky", "[sky][apparent]") {
  CatalogueStar s;
  s.ra_deg = 120.0;
  s.dec_deg = 40.0;
  s.pmra_mas_yr = 300.0;
  s.pmdec_mas_yr = -400.0;
  const double jd = kJ2000Jd + 10 * 365.25;  // 10 Julian years
  const Vec3 u0 = radec_to_vector(s.ra_deg, s.dec_deg), u = direction_at(s, jd);
  CHECK(angle_between(u0, u) / kArcsec == Approx(5.0).epsilon(1e-6));  // 10 yr x 500 mas/yr
  double ra = 0, dec = 0;
  vector_to_radec(u, ra, dec);
  CHECK((dec - 40.0) * 3600 == Approx(-4.0).epsilon(1e-5));
  CHECK((ra - 120.0) * 3600 * std::cos(40.0 * std::numbers::pi / 180) == Approx(3.0).epsilon(1e-4));
}

TEST_CASE("annual aberration: 20.5 arcsec at the ecliptic pole all year, none along the motion", "[sky][apparent]") {
  const Vec3 pole = radec_to_vector(270.0, 66.56071);  // north ecliptic pole (J2000)
  for (int d = 0; d < 365; d += 30) {
    const double jd = kJ2000Jd + 9000 + d;
    const Vec3 v = earth_velocity_km_s(jd);
    const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    CHECK(speed == Approx(29.79).epsilon(0.02));  // 29.3 .. 30.3 km/s over the year
    // Perpendicular to the motion: the full shift, atan(v/c) ~ 20.5 arcsec (+-2% for e).
    CHECK(angle_between(pole, aberrate(pole, v)) / kArcsec == Approx(20.49552).epsilon(0.02));
    const Vec3 apex{v[0] / speed, v[1] / speed, v[2] / speed};
    CHECK(angle_between(apex, aberrate(apex, v)) / kArcsec < 1e-6);
  }
  // The relativistic formula: sin(shift) = beta sin(theta) / ... ; at 90 deg, tan(shift) = beta gamma.
  const Vec3 v{0, 0, 3000.0};  // 0.01 c
  const double beta = 3000.0 / 299792.458;
  const Vec3 u = aberrate({1, 0, 0}, v);
  CHECK(std::atan2(u[2], u[0]) == Approx(std::atan(beta / std::sqrt(1 - beta * beta))).epsilon(1e-12));
}
