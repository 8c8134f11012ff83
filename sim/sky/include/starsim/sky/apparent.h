#pragma once
// Where a catalogue star is seen at an epoch: proper motion from the
// catalogue epoch, then (optionally) annual stellar aberration.
//
//   parameter              unit   default      meaning
//   epoch                  UTC    J2000.0      time of observation, "YYYY-MM-DDThh:mm:ss[.fff]"
//   aberration             -      none         none | earth (the Earth's orbital velocity at the
//                                              epoch) | velocity (observer_velocity_km_s)
//   observer_velocity_km_s km/s   -            observer's velocity, ICRS axes (velocity only)
//
// Proper motion: the direction moves along the tangent plane,
//   u(t) = normalise(u0 + dt (mu_a* p + mu_d q)),  p = east, q = north unit vectors at u0,
// dt in Julian years from the catalogue epoch J2000.0 (radial velocity and
// parallax ignored: below 1 mas/yr of apparent change for bright stars).
// Aberration: relativistic, u' = (u / g + (1 + u.b / (1 + 1/g)) b) / (1 + u.b),
// b = v / c, g = 1 / sqrt(1 - b^2) (Explanatory Supplement to the Astronomical
// Almanac, 3rd ed., Eq. 7.45; as SOFA iauAb without light deflection).
// The Earth's velocity: b = kappa (sin L - e sin w, -(cos L - e cos w), 0) on
// the ecliptic, L the Sun's true longitude, w the perihelion longitude,
// kappa = 20.49552 arcsec (Meeus, Astronomical Algorithms, 2nd ed., Eqs. 23.2
// and 25.2-25.4); rotated to ICRS by the J2000 obliquity 23.4392911 deg.
// Accuracy about 0.1 arcsec (the Earth's barycentric and diurnal motions are left out).
#include <string>

#include "starsim/sky/attitude.h"
#include "starsim/sky/catalogue.h"

namespace starsim::sky {

inline constexpr double kJ2000Jd = 2451545.0;  // 2000-01-01T12:00:00 TT

// Julian date of "YYYY-MM-DDThh:mm:ss[.fff]" (Gregorian calendar, years
// 1000..3000; a trailing "Z" is accepted). Throws std::invalid_argument with the reason.
double parse_iso_datetime(const std::string& text);
// "YYYY-MM-DDThh:mm:ss.sss" of a Julian date (millisecond, rounded).
std::string format_iso_datetime(double jd);

struct ApparentParams {
  double epoch_jd = kJ2000Jd;
  enum class Aberration { None, Earth, Velocity };
  Aberration aberration = Aberration::None;
  Vec3 observer_velocity_km_s{0, 0, 0};  // Velocity only
};

// The Earth's orbital velocity (km/s, ICRS axes) at a Julian date (Meeus, above).
Vec3 earth_velocity_km_s(double jd);
// The direction after relativistic aberration by an observer moving at v (km/s, |v| < c).
Vec3 aberrate(const Vec3& u, const Vec3& v_km_s);
// A star's direction at epoch_jd after proper motion (no aberration).
Vec3 direction_at(const CatalogueStar& s, double epoch_jd);

// The observer's velocity these parameters imply (zero for None).
Vec3 observer_velocity(const ApparentParams& p);
// The apparent direction of `s` (proper motion, then aberration by `v_km_s`).
Vec3 apparent_direction(const CatalogueStar& s, double epoch_jd, const Vec3& v_km_s);

}  // namespace starsim::sky
