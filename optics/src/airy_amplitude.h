#pragma once
// Internal: a(v) = 2 J1(v) / v, the Airy amplitude (Born & Wolf sec. 8.5.2),
// from one process-wide table, quintic Hermite interpolation on step 1/16 in v
// using a, a' = -2 J2(v)/v and a'' = -3 a'/v - a (from v a'' + 3 a' + v a = 0,
// the ODE of J1(v)/v); |error| < 1e-12 for v <= 4096, glibc j1 beyond.
namespace starsim::optics::detail {

double airy_amplitude(double v);

// J0, J1 (glibc j0/j1: fdlibm, ~50 ns, far faster than std::cyl_bessel_j here).
double bessel_j0(double x);
double bessel_j1(double x);

}  // namespace starsim::optics::detail
