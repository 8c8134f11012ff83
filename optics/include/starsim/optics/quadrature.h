#pragma once
// Gauss-Legendre quadrature (Golub & Welsch 1969; nodes by Newton iteration on
// P_n, Press et al., Numerical Recipes 3rd ed. section 4.6). Rules with 1..64
// nodes are computed once, on first use, and shared (thread-safe static init).
#include <cmath>
#include <span>

namespace starsim::optics {

// n-point rule on [-1, 1]: sum_i w_i f(x_i) is exact for polynomials of degree <= 2n-1.
struct GaussLegendreRule {
  std::span<const double> nodes;
  std::span<const double> weights;
};

// Rule with n nodes, 1 <= n <= 64 (throws std::out_of_range otherwise).
const GaussLegendreRule& gauss_legendre(int n);

// Integral of f over [a, b] with `pieces` equal sub-intervals of an n-point rule.
template <class F>
double integrate_gl(F&& f, double a, double b, int n, int pieces) {
  const GaussLegendreRule& g = gauss_legendre(n);
  const double h = (b - a) / pieces;
  double sum = 0.0;
  for (int p = 0; p < pieces; ++p) {
    const double mid = a + (p + 0.5) * h, half = 0.5 * h;
    double s = 0.0;
    for (std::size_t i = 0; i < g.nodes.size(); ++i) s += g.weights[i] * f(mid + half * g.nodes[i]);
    sum += s * half;
  }
  return sum;
}

// Integral over [a, b] of a function with square-root end-point behaviour
// (f ~ sqrt(r - a) or sqrt(b - r)): substitute r = a + (b - a)(1 - cos t)/2,
// t in [0, pi], which makes such integrands smooth, then apply integrate_gl.
template <class F>
double integrate_gl_sqrt_ends(F&& f, double a, double b, int n, int pieces) {
  const double half = 0.5 * (b - a);
  return integrate_gl(
      [&](double t) { return f(a + half * (1.0 - std::cos(t))) * half * std::sin(t); }, 0.0,
      3.14159265358979323846, n, pieces);
}

}  // namespace starsim::optics
