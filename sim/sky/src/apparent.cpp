#include "starsim/sky/apparent.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace starsim::sky {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kC_km_s = 299792.458;

// Days from 2000-01-01 (civil) of a Gregorian date (Hinnant's days_from_civil).
long long days_from_civil(long long y, unsigned m, unsigned d) {
  y -= m <= 2;
  const long long era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = unsigned(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + (long long)doe - 719468 - 10957;  // 10957 days 1970-01-01 .. 2000-01-01
}

void civil_from_days(long long z, long long& y, unsigned& m, unsigned& d) {
  z += 719468 + 10957;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const unsigned doe = unsigned(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  d = doy - (153 * mp + 2) / 5 + 1;
  m = mp < 10 ? mp + 3 : mp - 9;
  y = (long long)yoe + era * 400 + (m <= 2);
}

Vec3 normalised(Vec3 v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / n, v[1] / n, v[2] / n};
}

}  // namespace

double parse_iso_datetime(const std::string& text) {
  std::string t = text;
  if (!t.empty() && (t.back() == 'Z' || t.back() == 'z')) t.pop_back();
  int Y = 0, M = 0, D = 0, h = 0, mi = 0, n = 0;
  double s = 0;
  const bool ok = std::sscanf(t.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf%n", &Y, &M, &D, &h, &mi, &s, &n) == 6 &&
                  std::size_t(n) == t.size() && t.size() >= 19 && t[4] == '-' && t[7] == '-' && t[10] == 'T';
  if (!ok) throw std::invalid_argument("'" + text + "' is not a date-time YYYY-MM-DDThh:mm:ss[.fff]");
  static const int mdays[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (Y % 4 == 0 && Y % 100 != 0) || Y % 400 == 0;
  if (Y < 1000 || Y > 3000) throw std::invalid_argument("'" + text + "': the year must be in 1000..3000");
  if (M < 1 || M > 12 || D < 1 || D > mdays[M - 1] || (M == 2 && D == 29 && !leap) || h > 23 || mi > 59 ||
      !(s >= 0 && s < 60))
    throw std::invalid_argument("'" + text + "' is not a valid date and time");
  const long long days = days_from_civil(Y, unsigned(M), unsigned(D));
  return kJ2000Jd - 0.5 + double(days) + (h * 3600.0 + mi * 60.0 + s) / 86400.0;
}

std::string format_iso_datetime(double jd) {
  // Milliseconds since 2000-01-01T00:00:00, rounded once so that no field rolls over to 60.
  const double ms_total = std::round((jd - (kJ2000Jd - 0.5)) * 86400000.0);
  long long ms = (long long)ms_total;
  long long days = ms >= 0 ? ms / 86400000 : -((-ms + 86399999) / 86400000);
  long long rem = ms - days * 86400000;
  long long y = 0;
  unsigned m = 0, d = 0;
  civil_from_days(days, y, m, d);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04lld-%02u-%02uT%02lld:%02lld:%02lld.%03lld", y, m, d, rem / 3600000,
                rem / 60000 % 60, rem / 1000 % 60, rem % 1000);
  return buf;
}

Vec3 earth_velocity_km_s(double jd) {
  const double T = (jd - kJ2000Jd) / 36525.0;                                    // Julian centuries
  const double L0 = 280.46646 + 36000.76983 * T + 0.0003032 * T * T;             // Meeus Eq. 25.2
  const double M = (357.52911 + 35999.05029 * T - 0.0001537 * T * T) * kDeg;     // Eq. 25.3
  const double C = (1.914602 - 0.004817 * T - 0.000014 * T * T) * std::sin(M) +  // equation of centre
                   (0.019993 - 0.000101 * T) * std::sin(2 * M) + 0.000289 * std::sin(3 * M);
  const double sun = (L0 + C) * kDeg;                                            // true longitude
  const double e = 0.016708634 - 0.000042037 * T;                                // Eq. 25.4
  const double pi = (102.93735 + 1.71946 * T) * kDeg;                            // perihelion longitude
  const double kappa = 20.49552 / 206264.80624709636;                            // v / c, rad
  const double bx = kappa * (std::sin(sun) - e * std::sin(pi));                  // Eq. 23.2 as a velocity
  const double by = -kappa * (std::cos(sun) - e * std::cos(pi));
  const double eps = 23.4392911 * kDeg;                                          // J2000 obliquity
  return {kC_km_s * bx, kC_km_s * by * std::cos(eps), kC_km_s * by * std::sin(eps)};
}

Vec3 aberrate(const Vec3& u, const Vec3& v) {
  const Vec3 b{v[0] / kC_km_s, v[1] / kC_km_s, v[2] / kC_km_s};
  const double b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
  if (b2 == 0) return u;
  const double bm1 = std::sqrt(1.0 - b2);  // 1 / gamma
  const double ub = u[0] * b[0] + u[1] * b[1] + u[2] * b[2];
  const double w = 1.0 + ub / (1.0 + bm1);
  return normalised({(bm1 * u[0] + w * b[0]) / (1 + ub), (bm1 * u[1] + w * b[1]) / (1 + ub),
                     (bm1 * u[2] + w * b[2]) / (1 + ub)});
}

Vec3 direction_at(const CatalogueStar& s, double epoch_jd) {
  const Vec3 u = radec_to_vector(s.ra_deg, s.dec_deg);
  if (s.pmra_mas_yr == 0 && s.pmdec_mas_yr == 0) return u;
  const double dt = (epoch_jd - kJ2000Jd) / 365.25;  // Julian years
  const double ra = s.ra_deg * kDeg, dec = s.dec_deg * kDeg;
  const Vec3 p{-std::sin(ra), std::cos(ra), 0.0};                                          // east
  const Vec3 q{-std::sin(dec) * std::cos(ra), -std::sin(dec) * std::sin(ra), std::cos(dec)};  // north
  const double k = dt * kDeg / 3.6e6;  // mas -> rad, times years
  return normalised({u[0] + k * (s.pmra_mas_yr * p[0] + s.pmdec_mas_yr * q[0]),
                     u[1] + k * (s.pmra_mas_yr * p[1] + s.pmdec_mas_yr * q[1]),
                     u[2] + k * (s.pmra_mas_yr * p[2] + s.pmdec_mas_yr * q[2])});
}

Vec3 observer_velocity(const ApparentParams& p) {
  switch (p.aberration) {
    case ApparentParams::Aberration::Earth: return earth_velocity_km_s(p.epoch_jd);
    case ApparentParams::Aberration::Velocity: return p.observer_velocity_km_s;
    default: return {0, 0, 0};
  }
}

Vec3 apparent_direction(const CatalogueStar& s, double epoch_jd, const Vec3& v_km_s) {
  return aberrate(direction_at(s, epoch_jd), v_km_s);
}

}  // namespace starsim::sky
