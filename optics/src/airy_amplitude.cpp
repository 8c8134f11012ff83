#include "airy_amplitude.h"

#include <math.h>  // POSIX j0, j1, jn

#include <cmath>
#include <vector>

namespace starsim::optics::detail {
namespace {

constexpr double kStep = 1.0 / 16.0;
constexpr int kNodes = 65537;  // v in [0, 4096]

struct Table {
  std::vector<double> f, d1, d2;  // a, h a', h^2 a'' at node i
  Table() : f(kNodes), d1(kNodes), d2(kNodes) {
    for (int i = 0; i < kNodes; ++i) {
      const double v = i * kStep;
      double a, ap, app;
      if (i == 0) {
        a = 1.0; ap = 0.0; app = -0.25;  // a = 1 - v^2/8 + v^4/192 - ...
      } else {
        const double j1 = ::j1(v);
        const double j2 = v < 2.0 ? ::jn(2, v) : 2.0 * j1 / v - ::j0(v);  // J2 = 2 J1/v - J0
        a = 2.0 * j1 / v;
        ap = -2.0 * j2 / v;
        app = -3.0 * ap / v - a;
      }
      f[i] = a;
      d1[i] = kStep * ap;
      d2[i] = kStep * kStep * app;
    }
  }
};

const Table& table() {
  static const Table t;
  return t;
}

}  // namespace

double bessel_j0(double x) { return ::j0(x); }
double bessel_j1(double x) { return ::j1(x); }

double airy_amplitude(double v) {
  v = std::abs(v);
  const double u = v / kStep;
  if (u >= kNodes - 1) return 2.0 * ::j1(v) / v;
  const Table& tb = table();
  const int i = int(u);
  const double t = u - i, t2 = t * t, t3 = t2 * t, t4 = t3 * t, t5 = t4 * t;
  // Quintic Hermite basis on [0, 1].
  const double h0 = 1 - 10 * t3 + 15 * t4 - 6 * t5;
  const double h1 = t - 6 * t3 + 8 * t4 - 3 * t5;
  const double h2 = 0.5 * (t2 - 3 * t3 + 3 * t4 - t5);
  const double h3 = 10 * t3 - 15 * t4 + 6 * t5;
  const double h4 = -4 * t3 + 7 * t4 - 3 * t5;
  const double h5 = 0.5 * (t3 - 2 * t4 + t5);
  return h0 * tb.f[i] + h1 * tb.d1[i] + h2 * tb.d2[i] + h3 * tb.f[i + 1] + h4 * tb.d1[i + 1] +
         h5 * tb.d2[i + 1];
}

}  // namespace starsim::optics::detail
