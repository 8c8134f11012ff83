// GaussianPsf (parameter table in gaussian.h).
#include "starsim/optics/gaussian.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/optics/quadrature.h"

namespace starsim::optics {

void GaussianParams::validate() const {
  require(std::isfinite(sigma_x_px) && sigma_x_px > 0, "sigma_x_px", "must be a positive number");
  require(std::isfinite(sigma_y_px) && sigma_y_px > 0, "sigma_y_px", "must be a positive number");
  require(std::isfinite(angle_deg), "angle_deg", "must be finite");
}

double normal_interval_probability(double a, double b, double sigma) {
  const double k = 1.0 / (std::numbers::sqrt2 * sigma);
  const double ta = a * k, tb = b * k;
  // P = (erf(tb) - erf(ta)) / 2 with erf(t) = 1 - erfc(t), rewritten so that only
  // erfc of a same-signed argument is differenced (no cancellation in the tails).
  if (ta >= 0.0) return 0.5 * (std::erfc(ta) - std::erfc(tb));
  if (tb <= 0.0) return 0.5 * (std::erfc(-tb) - std::erfc(-ta));
  return 0.5 * (std::erf(tb) - std::erf(ta));
}

GaussianPsf::GaussianPsf(const GaussianParams& p, QuadratureParams q) : Psf(q), p_(p) {
  p_.validate();
  quad_.validate();
  const double a = p_.angle_deg * std::numbers::pi / 180.0;
  c_ = std::cos(a);
  s_ = std::sin(a);
  const double sx = p_.sigma_x_px, sy = p_.sigma_y_px;
  norm_ = 1.0 / (2.0 * std::numbers::pi * sx * sy);
  // Covariance R diag(sx^2, sy^2) R^T.
  const double vxx = c_ * c_ * sx * sx + s_ * s_ * sy * sy;
  const double vyy = s_ * s_ * sx * sx + c_ * c_ * sy * sy;
  const double vxy = c_ * s_ * (sx * sx - sy * sy);
  mx_ = std::sqrt(vxx);
  my_ = std::sqrt(vyy);
  const double quarter_turns = p_.angle_deg / 90.0;
  const bool multiple_of_90 = quarter_turns == std::round(quarter_turns);
  aligned_ = sx == sy || multiple_of_90;
  if (aligned_) {
    const bool swapped = sx != sy && std::llround(quarter_turns) % 2 != 0;
    ax_ = swapped ? sy : sx;
    ay_ = swapped ? sx : sy;
    mx_ = ax_;
    my_ = ay_;
  } else {
    cond_slope_ = vxy / vyy;      // regression of x on y
    cond_sigma_ = sx * sy / my_;  // sqrt(vxx - vxy^2 / vyy) = sqrt(det) / sqrt(vyy)
    // Length in y over which the integrand changes: the marginal width, or the
    // shift of the conditional mean by one conditional sigma.
    y_scale_ = cond_slope_ != 0.0 ? std::min(my_, cond_sigma_ / std::abs(cond_slope_)) : my_;
  }
}

double GaussianPsf::density(double dx, double dy) const {
  const double u = c_ * dx + s_ * dy, v = -s_ * dx + c_ * dy;
  const double sx = p_.sigma_x_px, sy = p_.sigma_y_px;
  return norm_ * std::exp(-0.5 * (u * u / (sx * sx) + v * v / (sy * sy)));
}

double GaussianPsf::integrate(const Rect& r) const {
  if (aligned_)
    return normal_interval_probability(r.x0, r.x1, ax_) * normal_interval_probability(r.y0, r.y1, ay_);
  // Integral over y of N(y; 0, my^2) * P(x0 < x < x1 | y) (conditional normal of a
  // bivariate Gaussian), Gauss-Legendre in y (rotated_pieces), y clipped to +-40 my.
  const double y0 = std::max(r.y0, -40.0 * my_), y1 = std::min(r.y1, 40.0 * my_);
  if (!(y1 > y0)) return 0.0;
  const int pieces = rotated_pieces(y1 - y0);
  const double inv = 1.0 / (std::numbers::sqrt2 * my_), pref = 1.0 / (std::sqrt(2.0 * std::numbers::pi) * my_);
  return integrate_gl(
      [&](double y) {
        const double m = cond_slope_ * y;
        const double t = y * inv;
        return pref * std::exp(-t * t) * normal_interval_probability(r.x0 - m, r.x1 - m, cond_sigma_);
      },
      y0, y1, quad_.order, pieces);
}

double GaussianPsf::radius(double eps) const {
  const double s = std::max(mx_, my_);
  if (!(eps > 0)) eps = 1e-300;
  if (eps >= 2.0) return 0.0;
  // Solve 2 erfc(R / (sqrt2 s)) = eps by bisection on t = R / (sqrt2 s).
  double lo = 0.0, hi = 40.0;
  for (int it = 0; it < 200 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (2.0 * std::erfc(mid) > eps ? lo : hi) = mid;
  }
  return hi * std::numbers::sqrt2 * s;
}

int GaussianPsf::rotated_pieces(double height) const {
  return std::max(quad_.subdivisions, int(std::ceil(0.5 * quad_.subdivisions * height / y_scale_)));
}

void GaussianPsf::integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0,
                                 int w, int h, double* out) const {
  if (!aligned_) {
    integrate_grid_rotated(cx, cy, ap, x0, y0, w, h, out);
    return;
  }
  // Separable: flux(i, j) = Px(i) * Py(j), one 1-D integral per column and per row.
  std::vector<double> px(std::size_t(std::max(w, 0))), py(std::size_t(std::max(h, 0)));
  for (int i = 0; i < w; ++i)
    px[i] = normal_interval_probability(x0 + i + ap.x_lo - cx, x0 + i + ap.x_hi - cx, ax_);
  for (int j = 0; j < h; ++j)
    py[j] = normal_interval_probability(y0 + j + ap.y_lo - cy, y0 + j + ap.y_hi - cy, ay_);
  for (int j = 0; j < h; ++j) {
    double* row = out + std::size_t(j) * std::size_t(w);
    const double fy = py[j];
    for (int i = 0; i < w; ++i) row[i] = px[i] * fy;
  }
}

void GaussianPsf::integrate_grid_rotated(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w,
                                         int h, double* out) const {
  // Same rule as integrate(), organised per row: the y nodes, their weights and
  // conditional means are shared by the row's pixels, and pixels that share an
  // edge (full-width apertures) share its erfc.
  if (w <= 0 || h <= 0) return;
  const bool shared = ap.x_hi - ap.x_lo == 1.0;
  const int ne = shared ? w + 1 : 2 * w;
  std::vector<double> edge(static_cast<std::size_t>(ne)), e_erfc(static_cast<std::size_t>(ne));
  std::vector<char> e_neg(static_cast<std::size_t>(ne));
  for (int i = 0; i < w; ++i) {
    if (shared) {
      edge[i] = x0 + i + ap.x_lo - cx;
      if (i == w - 1) edge[w] = x0 + i + ap.x_hi - cx;
    } else {
      edge[2 * i] = x0 + i + ap.x_lo - cx;
      edge[2 * i + 1] = x0 + i + ap.x_hi - cx;
    }
  }
  auto lo_edge = [&](int i) { return shared ? i : 2 * i; };
  auto hi_edge = [&](int i) { return shared ? i + 1 : 2 * i + 1; };
  const GaussLegendreRule& g = gauss_legendre(quad_.order);
  const double inv = 1.0 / (std::numbers::sqrt2 * my_), pref = 1.0 / (std::sqrt(2.0 * std::numbers::pi) * my_);
  const double kc = 1.0 / (std::numbers::sqrt2 * cond_sigma_);
  std::vector<double> acc(static_cast<std::size_t>(w));
  for (int j = 0; j < h; ++j) {
    double* row = out + std::size_t(j) * std::size_t(w);
    std::fill(acc.begin(), acc.end(), 0.0);
    const double ya = std::max(y0 + j + ap.y_lo - cy, -40.0 * my_), yb = std::min(y0 + j + ap.y_hi - cy, 40.0 * my_);
    if (yb > ya) {
      const int pieces = rotated_pieces(yb - ya);
      const double hp = (yb - ya) / pieces;
      for (int p = 0; p < pieces; ++p) {
        const double mid = ya + (p + 0.5) * hp;
        for (std::size_t k = 0; k < g.nodes.size(); ++k) {
          const double y = mid + 0.5 * hp * g.nodes[k], t = y * inv;
          const double wk = 0.5 * hp * g.weights[k] * pref * std::exp(-t * t);
          const double m = cond_slope_ * y;
          for (int e = 0; e < ne; ++e) {
            const double te = (edge[e] - m) * kc;
            e_neg[e] = te < 0;
            e_erfc[e] = std::erfc(std::abs(te));
          }
          for (int i = 0; i < w; ++i) {
            const int a = lo_edge(i), b = hi_edge(i);
            double prob;  // normal_interval_probability from the shared erfc values
            if (!e_neg[a]) prob = 0.5 * (e_erfc[a] - e_erfc[b]);
            else if (e_neg[b]) prob = 0.5 * (e_erfc[b] - e_erfc[a]);
            else prob = 1.0 - 0.5 * (e_erfc[a] + e_erfc[b]);
            acc[i] += wk * prob;
          }
        }
      }
    }
    std::copy(acc.begin(), acc.end(), row);
  }
}

}  // namespace starsim::optics
