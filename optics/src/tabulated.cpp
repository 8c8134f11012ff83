// TabulatedPsf (parameter table in tabulated.h).
#include "starsim/optics/tabulated.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "starsim/core/error.h"

namespace starsim::optics {
namespace {

// Integral of the unit tent max(0, 1 - |t|) from -inf to u.
double tent_cdf(double u) {
  if (u <= -1.0) return 0.0;
  if (u <= 0.0) return 0.5 * (1.0 + u) * (1.0 + u);
  if (u < 1.0) return 1.0 - 0.5 * (1.0 - u) * (1.0 - u);
  return 1.0;
}

}  // namespace

void TabulatedParams::validate() const {
  require(std::isfinite(sample_px) && sample_px > 0, "sample_px", "must be a positive number");
}

TabulatedPsf::TabulatedPsf(const ImageD& table, const TabulatedParams& p) : p_(p) {
  p_.validate();
  require(!table.empty(), "table", "PSF table is empty");
  nx_ = table.width();
  ny_ = table.height();
  double sum = 0, sx = 0, sy = 0;
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) {
      const double v = table(i, j);
      require(std::isfinite(v), "table", "non-finite sample at (" + std::to_string(i) + ", " + std::to_string(j) + ")");
      require(v >= 0, "table", "negative sample at (" + std::to_string(i) + ", " + std::to_string(j) +
                                   "); clip or background-subtract the table first");
      sum += v;
      sx += v * i;
      sy += v * j;
    }
  require(sum > 0, "table", "PSF table has no flux (all samples are zero)");
  ci_ = sx / sum;
  cj_ = sy / sum;
  // Each sample is the height of a tent of area s^2 px^2.
  const double s = p_.sample_px, k = 1.0 / (sum * s * s);
  v_.resize(std::size_t(nx_) * std::size_t(ny_));
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) v_[std::size_t(j) * nx_ + i] = table(i, j) * k;
}

double TabulatedPsf::density(double dx, double dy) const {
  const double u = dx / p_.sample_px + ci_, w = dy / p_.sample_px + cj_;
  const double fu = std::floor(u), fw = std::floor(w);
  const int i0 = int(fu), j0 = int(fw);
  const double tx = u - fu, ty = w - fw;
  auto at = [&](int i, int j) {
    return (i < 0 || j < 0 || i >= nx_ || j >= ny_) ? 0.0 : v_[std::size_t(j) * nx_ + i];
  };
  if (i0 < -1 || j0 < -1 || i0 >= nx_ || j0 >= ny_) return 0.0;
  return (1 - ty) * ((1 - tx) * at(i0, j0) + tx * at(i0 + 1, j0)) +
         ty * ((1 - tx) * at(i0, j0 + 1) + tx * at(i0 + 1, j0 + 1));
}

TabulatedPsf::Weights TabulatedPsf::axis_weights(double lo, double hi, double c, int n) const {
  // Tent of sample i spans ((i - c) s - s, (i - c) s + s); integral over [lo, hi].
  const double s = p_.sample_px;
  const double ulo = lo / s + c, uhi = hi / s + c;  // interval in index units
  const int first = std::max(0, int(std::floor(ulo)));
  const int last = std::min(n - 1, int(std::ceil(uhi)));
  Weights out;
  out.first = first;
  for (int i = first; i <= last; ++i) out.w.push_back(s * (tent_cdf(uhi - i) - tent_cdf(ulo - i)));
  return out;
}

double TabulatedPsf::combine(const Weights& wx, const Weights& wy) const {
  double total = 0;
  for (std::size_t b = 0; b < wy.w.size(); ++b) {
    if (wy.w[b] == 0) continue;
    const double* row = v_.data() + std::size_t(wy.first + int(b)) * nx_ + wx.first;
    double acc = 0;
    for (std::size_t a = 0; a < wx.w.size(); ++a) acc += wx.w[a] * row[a];
    total += wy.w[b] * acc;
  }
  return total;
}

double TabulatedPsf::integrate(const Rect& r) const {
  return combine(axis_weights(r.x0, r.x1, ci_, nx_), axis_weights(r.y0, r.y1, cj_, ny_));
}

double TabulatedPsf::radius(double eps) const {
  // (Chebyshev distance of the tent's far edge, flux of the sample), largest first.
  const double s = p_.sample_px;
  std::vector<std::pair<double, double>> d;
  d.reserve(v_.size());
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) {
      const double f = v_[std::size_t(j) * nx_ + i] * s * s;
      if (f > 0) d.emplace_back(std::max(std::abs(i - ci_), std::abs(j - cj_)) * s + s, f);
    }
  std::sort(d.begin(), d.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  double outside = 0;
  for (std::size_t k = 0; k < d.size(); ++k) {
    outside += d[k].second;
    if (outside > eps) return d[k].first;
  }
  return 0.0;
}

void TabulatedPsf::integrate_grid(double cx, double cy, const PixelAperture& ap, int x0, int y0, int w,
                                  int h, double* out) const {
  std::vector<Weights> wx(std::size_t(std::max(w, 0))), wy(std::size_t(std::max(h, 0)));
  for (int i = 0; i < w; ++i) wx[i] = axis_weights(x0 + i + ap.x_lo - cx, x0 + i + ap.x_hi - cx, ci_, nx_);
  for (int j = 0; j < h; ++j) wy[j] = axis_weights(y0 + j + ap.y_lo - cy, y0 + j + ap.y_hi - cy, cj_, ny_);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) out[std::size_t(j) * w + i] = combine(wx[i], wy[j]);
}

}  // namespace starsim::optics
