// Quantiles of the normal and Student t distributions (regress.h).
#include <cmath>
#include <limits>

#include "starsim/study/regress.h"

namespace starsim::study {

namespace {

// Continued fraction of the regularized incomplete beta function, evaluated
// by the modified Lentz method (A&S 26.5.8); converges fast for x < (a+1)/(a+b+2).
double beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double f = d;
  for (int m = 1; m <= 500; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));  // even step d_{2m}
    d = 1.0 + num * d;
    c = 1.0 + num / c;
    if (std::abs(d) < tiny) d = tiny;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    f *= c * d;
    num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));  // odd step d_{2m+1}
    d = 1.0 + num * d;
    c = 1.0 + num / c;
    if (std::abs(d) < tiny) d = tiny;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = c * d;
    f *= delta;
    if (std::abs(delta - 1.0) < 1e-15) break;
  }
  return f;
}

// I_x(a, b), A&S 26.5.8 with the symmetry I_x(a, b) = 1 - I_{1-x}(b, a).
double incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0.0;
  if (x >= 1) return 1.0;
  const double lead =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1.0) / (a + b + 2.0)) return lead * beta_fraction(a, b, x) / a;
  return 1.0 - lead * beta_fraction(b, a, 1.0 - x) / b;
}

// Upper tail P(T > t) for t >= 0 without cancellation near 1.
double t_upper(double t, double nu) {
  if (!std::isfinite(nu) || nu > 1e7) return 0.5 * std::erfc(t / std::sqrt(2.0));
  return 0.5 * incomplete_beta(nu / 2.0, 0.5, nu / (nu + t * t));  // A&S 26.7.1
}

// t >= 0 with t_upper(t, nu) = q (0 < q <= 0.5), by bisection (monotone).
double t_upper_inverse(double q, double nu) {
  double lo = 0.0, hi = 1.0;
  while (t_upper(hi, nu) > q && hi < 1e300) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-13 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (t_upper(mid, nu) > q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

double student_t_cdf(double t, double nu) {
  if (std::isnan(t) || !(nu > 0)) return std::numeric_limits<double>::quiet_NaN();
  const double u = t_upper(std::abs(t), nu);
  return t >= 0 ? 1.0 - u : u;
}

double student_t_quantile(double p, double nu) {
  if (!(p > 0 && p < 1) || !(nu > 0)) return std::numeric_limits<double>::quiet_NaN();
  if (p == 0.5) return 0.0;
  const double t = t_upper_inverse(p > 0.5 ? 1.0 - p : p, nu);
  return p > 0.5 ? t : -t;
}

double normal_quantile(double p) { return student_t_quantile(p, std::numeric_limits<double>::infinity()); }

}  // namespace starsim::study
