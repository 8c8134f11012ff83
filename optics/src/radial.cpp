// RadialPsf pixel integration by the arc-angle method (see radial.h) and RadialTable.
#include "starsim/optics/radial.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "starsim/optics/quadrature.h"

namespace starsim::optics {
namespace {

// One bound of the angular interval of the circle of radius r inside a
// first-quadrant rectangle [a0, a1] x [b0, b1], as a direction vector
// (angle = atan2(y, x)): acos(c / r) -> (c, sqrt(r^2 - c^2)), asin(c / r) ->
// (sqrt(r^2 - c^2), c), or a constant angle 0 / pi/2. Within one piece between
// kinks each bound is one fixed branch.
struct Bound {
  enum Kind { Zero, HalfPi, Acos, Asin } kind = Zero;
  double c = 0;
  void vec(double r, double& x, double& y) const {
    switch (kind) {
      case Zero: x = 1; y = 0; return;
      case HalfPi: x = 0; y = 1; return;
      case Acos: x = c; y = std::sqrt(std::max(0.0, (r - c) * (r + c))); return;
      case Asin: x = std::sqrt(std::max(0.0, (r - c) * (r + c))); y = c; return;
    }
  }
  double angle(double r) const { double x, y; vec(r, x, y); return std::atan2(y, x); }
  bool singular() const { return (kind == Acos || kind == Asin) && c > 0; }
};

// Branches active at radius r: theta in [max(acos(a1/r), asin(b0/r)), min(acos(a0/r), asin(b1/r))]
// (cos decreases and sin increases on [0, pi/2]; acos(x >= 1) = 0, asin(x >= 1) = pi/2).
void active_bounds(double r, double a0, double a1, double b0, double b1, Bound& lo, Bound& hi) {
  const Bound lo1 = a1 < r ? Bound{Bound::Acos, a1} : Bound{Bound::Zero, 0};
  const Bound lo2 = b0 < r ? Bound{Bound::Asin, b0} : Bound{Bound::HalfPi, 0};
  const Bound hi1 = a0 < r ? Bound{Bound::Acos, a0} : Bound{Bound::Zero, 0};
  const Bound hi2 = b1 < r ? Bound{Bound::Asin, b1} : Bound{Bound::HalfPi, 0};
  lo = lo1.angle(r) >= lo2.angle(r) ? lo1 : lo2;
  hi = hi1.angle(r) <= hi2.angle(r) ? hi1 : hi2;
}

}  // namespace

double RadialPsf::density(double dx, double dy) const { return profile(std::hypot(dx, dy)); }

double RadialPsf::integrate(const Rect& rect) const {
  // Split the rectangle by the axes into quadrant pieces, reflect each into the first quadrant.
  struct Quadrant { double a0, a1, b0, b1; };
  std::array<Quadrant, 4> quads{};
  int nq = 0;
  const double xs[2][2] = {{std::max(rect.x0, 0.0), std::max(rect.x1, 0.0)},
                           {std::max(-rect.x1, 0.0), std::max(-rect.x0, 0.0)}};
  const double ys[2][2] = {{std::max(rect.y0, 0.0), std::max(rect.y1, 0.0)},
                           {std::max(-rect.y1, 0.0), std::max(-rect.y0, 0.0)}};
  for (const auto& x : xs)
    for (const auto& y : ys)
      if (x[1] > x[0] && y[1] > y[0]) quads[nq++] = {x[0], x[1], y[0], y[1]};

  const int order = quad_.order, sub = quad_.subdivisions;
  const double hmax = 2.0 * radial_scale_px() / sub;
  const GaussLegendreRule& g = gauss_legendre(order);
  double total = 0.0;
  for (int k = 0; k < nq; ++k) {
    const Quadrant& q = quads[k];
    const double rmin = std::hypot(q.a0, q.b0), rmax = std::hypot(q.a1, q.b1);
    // Kinks of Theta(r): edge distances and the two off-diagonal corners.
    std::array<double, 8> cut{rmin, q.a0, q.a1, q.b0, q.b1, std::hypot(q.a0, q.b1), std::hypot(q.a1, q.b0), rmax};
    std::sort(cut.begin(), cut.end());
    double prev = rmin;
    for (double c : cut) {
      if (c <= prev || c > rmax) continue;
      const double a = prev, len = c - prev;
      prev = c;
      Bound lo, hi;
      active_bounds(a + 0.5 * len, q.a0, q.a1, q.b0, q.b1, lo, hi);
      // Integrand p(r) r Theta(r), Theta = angle from the lo to the hi direction.
      auto f = [&](double r) {
        double lx, ly, hx, hy;
        lo.vec(r, lx, ly);
        hi.vec(r, hx, hy);
        const double theta = std::atan2(lx * hy - ly * hx, lx * hx + ly * hy);
        return theta > 0 ? profile(r) * r * theta : 0.0;
      };
      // Square-root branch points of the active bounds lie at r = c <= a; the
      // nearest one, s, is removed by r = s + u^2 on the first sub-interval.
      double s = -1;
      if (lo.singular()) s = std::max(s, lo.c);
      if (hi.singular()) s = std::max(s, hi.c);
      const int m = std::max(sub, int(std::ceil(len / hmax)));
      const double h = len / m;
      double piece = 0.0;
      for (int p = 0; p < m; ++p) {
        const double r0 = a + p * h, r1 = r0 + h;
        if (p == 0 && s >= 0 && a - s < h) {
          // u in [sqrt(a - s), sqrt(r1 - s)], in two halves (dr/du = 2u spreads the
          // nodes towards r1; the halves keep the r spacing near that of the other parts).
          const double u0 = std::sqrt(std::max(0.0, a - s)), u1 = std::sqrt(r1 - s);
          const double half = 0.25 * (u1 - u0);
          for (int hpart = 0; hpart < 2; ++hpart) {
            const double mid = u0 + (2 * hpart + 1) * half;
            double acc = 0;
            for (std::size_t i = 0; i < g.nodes.size(); ++i) {
              const double u = mid + half * g.nodes[i];
              acc += g.weights[i] * f(s + u * u) * 2.0 * u;
            }
            piece += acc * half;
          }
        } else {
          const double mid = 0.5 * (r0 + r1), half = 0.5 * h;
          double acc = 0;
          for (std::size_t i = 0; i < g.nodes.size(); ++i) acc += g.weights[i] * f(mid + half * g.nodes[i]);
          piece += acc * half;
        }
      }
      total += piece;
    }
  }
  return total;
}

double RadialPsf::radius_enclosing(double fraction) const {
  if (fraction <= 0.0) return 0.0;
  double hi = radial_scale_px();
  const double cap = 1e6 * std::max(1.0, hi);
  while (encircled_energy(hi) < fraction && hi < cap) hi *= 2.0;
  double lo = 0.0;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (encircled_energy(mid) < fraction ? lo : hi) = mid;
  }
  return hi;
}

double RadialPsf::radius(double eps) const {
  const double cap = max_radius_px();
  if (1.0 - encircled_energy(cap) > eps) return cap;
  double lo = 0.0, hi = cap;
  for (int it = 0; it < 200 && hi - lo > 1e-9 * cap; ++it) {
    const double mid = 0.5 * (lo + hi);
    (1.0 - encircled_energy(mid) > eps ? lo : hi) = mid;
  }
  return hi;
}

// ---------------------------------------------------------------------------

RadialTable::RadialTable(double start_px, double step_px, double end_px, const std::function<double(double)>& f)
    : r0_(start_px), h_(step_px) {
  const std::size_t n = std::size_t(std::max(1.0, std::ceil((end_px - start_px) / step_px)));
  end_ = r0_ + double(n) * h_;
  v_.resize(n + 6);
  for (std::size_t i = 0; i < v_.size(); ++i) v_[i] = f(std::abs(r0_ + (double(i) - 2.0) * h_));
  cum_.assign(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) cum_[i + 1] = cum_[i] + interval_integral(i, 1.0);
}

double RadialTable::interpolate(std::size_t i, double t) const {
  // 6-point Lagrange on nodes i-2 .. i+3 (stored at i .. i+5), t in [0, 1].
  const double* v = v_.data() + i;
  const double tm2 = t + 2, tm1 = t + 1, t0 = t, t1 = t - 1, t2 = t - 2, t3 = t - 3;
  return -tm1 * t0 * t1 * t2 * t3 / 120.0 * v[0] + tm2 * t0 * t1 * t2 * t3 / 24.0 * v[1] -
         tm2 * tm1 * t1 * t2 * t3 / 12.0 * v[2] + tm2 * tm1 * t0 * t2 * t3 / 12.0 * v[3] -
         tm2 * tm1 * t0 * t1 * t3 / 24.0 * v[4] + tm2 * tm1 * t0 * t1 * t2 / 120.0 * v[5];
}

double RadialTable::value(double r) const {
  if (v_.empty()) return 0.0;
  if (r == end_) return v_[v_.size() - 4];
  if (!(r < end_) || r < r0_) return 0.0;
  const double u = (r - r0_) / h_;
  const std::size_t i = std::min(std::size_t(u), cum_.size() - 2);
  return interpolate(i, u - double(i));
}

double RadialTable::interval_integral(std::size_t i, double t1) const {
  // 4-point Gauss-Legendre of 2 pi r value(r): exact for the degree-6 integrand.
  static constexpr double x[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                  0.8611363115940526};
  static constexpr double w[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                  0.3478548451374538};
  const double a = r0_ + double(i) * h_, half = 0.5 * t1 * h_;
  double s = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double r = a + half * (1.0 + x[k]);
    s += w[k] * 2.0 * std::numbers::pi * r * interpolate(i, (r - a) / h_);
  }
  return s * half;
}

double RadialTable::encircled(double r) const {
  if (cum_.empty() || r <= r0_) return 0.0;
  if (r >= end_) return cum_.back();
  const double u = (r - r0_) / h_;
  const std::size_t i = std::min(std::size_t(u), cum_.size() - 2);
  return cum_[i] + interval_integral(i, u - double(i));
}

void RadialTable::scale(double factor) {
  for (double& v : v_) v *= factor;
  for (double& c : cum_) c *= factor;
}

}  // namespace starsim::optics
