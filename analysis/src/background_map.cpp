// Background and noise maps on a mesh (background_map.h).
#include "starsim/analysis/background_map.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "starsim/core/error.h"

namespace starsim::analysis {

void BackgroundMapParams::validate() const {
  require(box_px >= 4 && box_px <= 4096, "box_px", "must be in 4..4096 px");
  require(filter_boxes >= 1 && filter_boxes <= 15 && filter_boxes % 2 == 1, "filter_boxes",
          "must be odd, 1..15 (1 = no filter)");
  require(std::isfinite(clip_sigma) && clip_sigma >= 1.0 && clip_sigma <= 10.0, "clip_sigma", "must be in [1, 10]");
  require(max_iterations >= 1 && max_iterations <= 1000, "max_iterations", "must be in 1..1000");
}

namespace {

struct BoxEstimate {
  bool good = false;
  double level = 0, rms = 0;
};

// The median of v[lo, hi) (sorted); for integer data the grouped median:
// the values are unit-wide bins and the median is interpolated within its bin.
double median_of(const std::vector<float>& v, std::size_t lo, std::size_t hi, bool integers) {
  const std::size_t n = hi - lo;
  if (!integers) return n % 2 ? v[lo + n / 2] : 0.5 * (double(v[lo + n / 2 - 1]) + double(v[lo + n / 2]));
  const float m = v[lo + n / 2];
  const std::size_t below = std::size_t(std::lower_bound(v.begin() + std::ptrdiff_t(lo), v.begin() + std::ptrdiff_t(hi), m) -
                                        (v.begin() + std::ptrdiff_t(lo)));
  const std::size_t equal = std::size_t(std::upper_bound(v.begin() + std::ptrdiff_t(lo), v.begin() + std::ptrdiff_t(hi), m) -
                                        v.begin()) - lo - below;
  return double(m) - 0.5 + (0.5 * double(n) - double(below)) / double(equal);
}

BoxEstimate estimate_box(std::vector<float>& v, std::size_t box_pixels, const BackgroundMapParams& p) {
  BoxEstimate e;
  if (2 * v.size() < box_pixels || v.size() < 3) return e;
  std::sort(v.begin(), v.end());
  const bool integers = std::all_of(v.begin(), v.end(), [](float x) { return x == std::floor(x); });
  // Prefix sums relative to the middle value (no cancellation).
  const std::size_t n = v.size();
  const double ref = v[n / 2];
  std::vector<double> s1(n + 1, 0.0), s2(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = double(v[i]) - ref;
    s1[i + 1] = s1[i] + d;
    s2[i + 1] = s2[i] + d * d;
  }
  auto moments = [&](std::size_t lo, std::size_t hi, double& mean, double& sd) {
    const double m = double(hi - lo), a = s1[hi] - s1[lo], b = s2[hi] - s2[lo];
    mean = ref + a / m;
    sd = std::sqrt(std::max(b / m - (a / m) * (a / m), 0.0));
  };
  auto range = [&](double a, double b, std::size_t& lo, std::size_t& hi) {
    lo = std::size_t(std::lower_bound(v.begin(), v.end(), a, [](float x, double t) { return double(x) < t; }) - v.begin());
    hi = std::size_t(std::upper_bound(v.begin(), v.end(), b, [](double t, float x) { return t < double(x); }) - v.begin());
  };
  double mean = 0, sd = 0;
  moments(0, n, mean, sd);
  std::size_t lo = 0, hi = n;
  range(mean - 2 * sd, mean + 2 * sd, lo, hi);  // SExtractor's first cut
  if (hi - lo < 3) return e;
  moments(lo, hi, mean, sd);
  const double bound_lo = mean - 5 * sd, bound_hi = mean + 5 * sd;  // the extent of SExtractor's histogram
  double med = median_of(v, lo, hi, integers), prev = std::numeric_limits<double>::infinity();
  for (int it = 0; it < p.max_iterations && sd > 0 && std::fabs(sd / prev - 1.0) > 1e-4; ++it) {
    prev = sd;
    std::size_t l2 = 0, h2 = 0;
    range(std::max(med - p.clip_sigma * sd, bound_lo), std::min(med + p.clip_sigma * sd, bound_hi), l2, h2);
    if (h2 - l2 < 3) break;
    lo = l2;
    hi = h2;
    moments(lo, hi, mean, sd);
    med = median_of(v, lo, hi, integers);
  }
  e.good = true;
  e.level = (sd > 0 && std::fabs(mean - med) < 0.3 * sd) ? 2.5 * med - 1.5 * mean : med;  // mode (SExtractor)
  e.rms = sd;
  return e;
}

double median_inplace(std::vector<double>& v) {
  auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2) return *mid;
  const double hi = *mid;
  return 0.5 * (*std::max_element(v.begin(), mid) + hi);
}

// Natural cubic spline through (t[i], y[i]) (t increasing): second derivatives.
std::vector<double> spline_second(const std::vector<double>& t, const std::vector<double>& y) {
  const std::size_t n = t.size();
  std::vector<double> m(n, 0.0);
  if (n < 3) return m;
  std::vector<double> c(n, 0.0), d(n, 0.0);  // Thomas algorithm on the interior equations
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
    const double a = h0 / 6, b = (h0 + h1) / 3, cc = h1 / 6;
    const double r = (y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0;
    const double den = b - a * c[i - 1];
    c[i] = cc / den;
    d[i] = (r - a * d[i - 1]) / den;
  }
  for (std::size_t i = n - 2; i >= 1; --i) {
    m[i] = d[i] - c[i] * m[i + 1];
    if (i == 1) break;
  }
  return m;
}

double spline_at(const std::vector<double>& t, const std::vector<double>& y, const std::vector<double>& m, double x) {
  const std::size_t n = t.size();
  if (n == 1) return y[0];
  std::size_t k = std::size_t(std::upper_bound(t.begin(), t.end(), x) - t.begin());
  k = std::clamp<std::size_t>(k, 1, n - 1) - 1;  // interval [t[k], t[k+1]], the end ones beyond the nodes
  const double h = t[k + 1] - t[k], a = (t[k + 1] - x) / h, b = 1 - a;
  return a * y[k] + b * y[k + 1] + ((a * a * a - a) * m[k] + (b * b * b - b) * m[k + 1]) * h * h / 6;
}

}  // namespace

BackgroundMap estimate_background_map(const ImageF& img, const BackgroundMapParams& p) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("estimate_background_map: empty image");
  const int W = img.width(), H = img.height(), B = p.box_px;
  BackgroundMap out;
  out.box_px = B;
  out.nx = (W - 1) / B + 1;
  out.ny = (H - 1) / B + 1;
  const int nx = out.nx, ny = out.ny;
  std::vector<BoxEstimate> est(std::size_t(nx) * std::size_t(ny));
  tbb::parallel_for(0, nx * ny, [&](int k) {
    const int bx = k % nx, by = k / nx;
    const int x0 = bx * B, y0 = by * B, w = std::min(B, W - x0), h = std::min(B, H - y0);
    std::vector<float> v;
    v.reserve(std::size_t(w) * std::size_t(h));
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x)
        if (std::isfinite(img.row(y)[x])) v.push_back(img.row(y)[x]);
    est[std::size_t(k)] = estimate_box(v, std::size_t(w) * std::size_t(h), p);
  });
  // Bad boxes take their nearest good box's values.
  std::vector<double> level(est.size()), rms(est.size());
  bool any = false;
  for (const auto& e : est) any = any || e.good;
  if (!any) throw std::invalid_argument("estimate_background_map: no box has enough finite pixels");
  for (int k = 0; k < nx * ny; ++k) {
    if (est[std::size_t(k)].good) {
      level[std::size_t(k)] = est[std::size_t(k)].level;
      rms[std::size_t(k)] = est[std::size_t(k)].rms;
      continue;
    }
    // The mean of the nearest good boxes (all those at the smallest distance).
    double d2 = std::numeric_limits<double>::infinity(), sl = 0, sr = 0;
    int count = 0;
    for (int j = 0; j < nx * ny; ++j) {
      if (!est[std::size_t(j)].good) continue;
      const double dx = j % nx - k % nx, dy = j / nx - k / nx, d = dx * dx + dy * dy;
      if (d < d2) d2 = d, sl = 0, sr = 0, count = 0;
      if (d == d2) sl += est[std::size_t(j)].level, sr += est[std::size_t(j)].rms, ++count;
    }
    level[std::size_t(k)] = sl / count;
    rms[std::size_t(k)] = sr / count;
  }
  // Median filter over the mesh. Near the mesh's edges the window shrinks
  // symmetrically (as SExtractor's filterback), so that a gradient does not
  // bias the edge boxes: an edge box is filtered along the edge only.
  out.mesh_level = level;
  out.mesh_rms = rms;
  const int r = p.filter_boxes / 2;
  if (r > 0)
    for (int by = 0; by < ny; ++by)
      for (int bx = 0; bx < nx; ++bx) {
        std::vector<double> a, b;
        const int rx = std::min({r, bx, nx - 1 - bx}), ry = std::min({r, by, ny - 1 - by});
        for (int j = by - ry; j <= by + ry; ++j)
          for (int i = bx - rx; i <= bx + rx; ++i) {
            a.push_back(level[std::size_t(j * nx + i)]);
            b.push_back(rms[std::size_t(j * nx + i)]);
          }
        out.mesh_level[std::size_t(by * nx + bx)] = median_inplace(a);
        out.mesh_rms[std::size_t(by * nx + bx)] = median_inplace(b);
      }
  {
    std::vector<double> a = out.mesh_level, b = out.mesh_rms;
    out.global_level = median_inplace(a);
    out.global_rms = median_inplace(b);
  }
  // Bicubic splines: along y through each mesh column, then along x on every row.
  std::vector<double> tx(static_cast<std::size_t>(nx)), ty(static_cast<std::size_t>(ny));
  for (int i = 0; i < nx; ++i) tx[std::size_t(i)] = i * B + 0.5 * (std::min(B, W - i * B) - 1);
  for (int j = 0; j < ny; ++j) ty[std::size_t(j)] = j * B + 0.5 * (std::min(B, H - j * B) - 1);
  out.level = ImageF(img.window());
  out.rms = ImageF(img.window());
  for (int map = 0; map < 2; ++map) {
    const std::vector<double>& mesh = map == 0 ? out.mesh_level : out.mesh_rms;
    ImageF& dst = map == 0 ? out.level : out.rms;
    std::vector<std::vector<double>> col(static_cast<std::size_t>(nx)), col_m(static_cast<std::size_t>(nx));
    for (int i = 0; i < nx; ++i) {
      col[std::size_t(i)].resize(std::size_t(ny));
      for (int j = 0; j < ny; ++j) col[std::size_t(i)][std::size_t(j)] = mesh[std::size_t(j * nx + i)];
      col_m[std::size_t(i)] = spline_second(ty, col[std::size_t(i)]);
    }
    tbb::parallel_for(0, H, [&](int y) {
      std::vector<double> node(static_cast<std::size_t>(nx));
      for (int i = 0; i < nx; ++i)
        node[std::size_t(i)] = spline_at(ty, col[std::size_t(i)], col_m[std::size_t(i)], y);
      const std::vector<double> m = spline_second(tx, node);
      float* row = dst.row(y);
      for (int x = 0; x < W; ++x) row[x] = float(spline_at(tx, node, m, x));
    });
  }
  return out;
}

}  // namespace starsim::analysis
