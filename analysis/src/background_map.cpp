// Background and noise maps on a mesh (background_map.h).
#include "starsim/analysis/background_map.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "starsim/core/error.h"
#include "starsim/core/parallel.h"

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

// A box's sample in sorted order, as positions 0..n: either the sorted
// values, or (raw integer DN) their histogram, whose positions are counts.
// Both give the same numbers: moments over a range of positions, the range
// of positions whose values lie in [a, b], and the median of a range.

// Sorted values.
class SortedSample {
 public:
  explicit SortedSample(std::vector<float>& v, bool integers) : v_(v), integers_(integers) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    ref_ = v[n / 2];  // prefix sums relative to the middle value (no cancellation)
    s1_.assign(n + 1, 0.0);
    s2_.assign(n + 1, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const double d = double(v[i]) - ref_;
      s1_[i + 1] = s1_[i] + d;
      s2_[i + 1] = s2_[i] + d * d;
    }
  }
  std::size_t size() const { return v_.size(); }
  double ref() const { return ref_; }
  double s1(std::size_t i) const { return s1_[i]; }
  double s2(std::size_t i) const { return s2_[i]; }
  void range(double a, double b, std::size_t& lo, std::size_t& hi) const {
    lo = std::size_t(std::lower_bound(v_.begin(), v_.end(), a, [](float x, double t) { return double(x) < t; }) - v_.begin());
    hi = std::size_t(std::upper_bound(v_.begin(), v_.end(), b, [](double t, float x) { return t < double(x); }) - v_.begin());
  }
  // The median of positions [lo, hi); for integer data the grouped median:
  // the values are unit-wide bins and the median is interpolated within its bin.
  double median(std::size_t lo, std::size_t hi) const {
    const std::size_t n = hi - lo;
    const auto& v = v_;
    if (!integers_) return n % 2 ? v[lo + n / 2] : 0.5 * (double(v[lo + n / 2 - 1]) + double(v[lo + n / 2]));
    const float m = v[lo + n / 2];
    const auto b = v.begin() + std::ptrdiff_t(lo), e = v.begin() + std::ptrdiff_t(hi);
    const std::size_t below = std::size_t(std::lower_bound(b, e, m) - b);
    const std::size_t equal = std::size_t(std::upper_bound(b, e, m) - b) - below;
    return double(m) - 0.5 + (0.5 * double(n) - double(below)) / double(equal);
  }

 private:
  std::vector<float>& v_;
  bool integers_;
  double ref_ = 0;
  std::vector<double> s1_, s2_;
};

// Integer values base .. base + counts.size() - 1 with their counts; the
// prefix sums only at bin boundaries, which is where range() puts positions.
class HistogramSample {
 public:
  HistogramSample(float base, std::vector<std::uint32_t> counts) : base_(base), c_(std::move(counts)) {
    const std::size_t m = c_.size();
    cum_.assign(m + 1, 0);
    for (std::size_t i = 0; i < m; ++i) cum_[i + 1] = cum_[i] + c_[i];
    const std::size_t n = cum_.back();
    ref_ = value(bin_of(n / 2));
    s1_.assign(m + 1, 0.0);
    s2_.assign(m + 1, 0.0);
    for (std::size_t i = 0; i < m; ++i) {
      const double d = value(i) - ref_;
      s1_[i + 1] = s1_[i] + double(c_[i]) * d;
      s2_[i + 1] = s2_[i] + double(c_[i]) * d * d;
    }
  }
  std::size_t size() const { return cum_.back(); }
  double ref() const { return ref_; }
  double s1(std::size_t pos) const { return s1_[boundary(pos)]; }
  double s2(std::size_t pos) const { return s2_[boundary(pos)]; }
  void range(double a, double b, std::size_t& lo, std::size_t& hi) const {
    // Bins with value >= a start at ceil(a - base); bins with value <= b end after floor(b - base).
    const double m = double(c_.size());
    const double first = std::clamp(std::ceil(a - base_), 0.0, m), last = std::clamp(std::floor(b - base_) + 1.0, 0.0, m);
    lo = cum_[std::size_t(first)];
    hi = cum_[std::size_t(std::max(first, last))];
  }
  double median(std::size_t lo, std::size_t hi) const {
    const std::size_t n = hi - lo, bin = bin_of(lo + n / 2);
    const double below = double(cum_[bin] - lo), equal = double(c_[bin]);
    return value(bin) - 0.5 + (0.5 * double(n) - below) / equal;
  }

 private:
  double value(std::size_t bin) const { return double(base_) + double(bin); }
  std::size_t bin_of(std::size_t pos) const {  // the bin holding sorted position pos
    return std::size_t(std::upper_bound(cum_.begin(), cum_.end(), pos) - cum_.begin()) - 1;
  }
  std::size_t boundary(std::size_t pos) const {  // the bin boundary at position pos
    return std::size_t(std::lower_bound(cum_.begin(), cum_.end(), pos) - cum_.begin());
  }
  float base_;
  std::vector<std::uint32_t> c_;
  std::vector<std::size_t> cum_;
  double ref_ = 0;
  std::vector<double> s1_, s2_;
};

template <class Sample>
BoxEstimate estimate_sample(const Sample& v, const BackgroundMapParams& p) {
  BoxEstimate e;
  const std::size_t n = v.size();
  const double ref = v.ref();
  auto moments = [&](std::size_t lo, std::size_t hi, double& mean, double& sd) {
    const double m = double(hi - lo), a = v.s1(hi) - v.s1(lo), b = v.s2(hi) - v.s2(lo);
    mean = ref + a / m;
    sd = std::sqrt(std::max(b / m - (a / m) * (a / m), 0.0));
  };
  double mean = 0, sd = 0;
  moments(0, n, mean, sd);
  std::size_t lo = 0, hi = n;
  v.range(mean - 2 * sd, mean + 2 * sd, lo, hi);  // SExtractor's first cut
  if (hi - lo < 3) return e;
  moments(lo, hi, mean, sd);
  const double bound_lo = mean - 5 * sd, bound_hi = mean + 5 * sd;  // the extent of SExtractor's histogram
  double med = v.median(lo, hi), prev = std::numeric_limits<double>::infinity();
  for (int it = 0; it < p.max_iterations && sd > 0 && std::fabs(sd / prev - 1.0) > 1e-4; ++it) {
    prev = sd;
    std::size_t l2 = 0, h2 = 0;
    v.range(std::max(med - p.clip_sigma * sd, bound_lo), std::min(med + p.clip_sigma * sd, bound_hi), l2, h2);
    if (h2 - l2 < 3) break;
    lo = l2;
    hi = h2;
    moments(lo, hi, mean, sd);
    med = v.median(lo, hi);
  }
  e.good = true;
  e.level = (sd > 0 && std::fabs(mean - med) < 0.3 * sd) ? 2.5 * med - 1.5 * mean : med;  // mode (SExtractor)
  e.rms = sd;
  return e;
}

// Whether a float holds an integer, without libm's floor (|x| >= 2^23 always does).
inline bool is_integer(float x) { return std::fabs(x) >= 8388608.0f || x == float(static_cast<std::int32_t>(x)); }

// The finite pixels of a box and what decides how they are sorted.
struct BoxSample {
  std::vector<float> v;
  float lo = std::numeric_limits<float>::infinity(), hi = -std::numeric_limits<float>::infinity();
  bool integers = true;
};

// Integer data of a modest range (raw DN) go through their histogram, O(n + range).
BoxEstimate estimate_box(BoxSample& b, std::size_t box_pixels, const BackgroundMapParams& p) {
  auto& v = b.v;
  if (2 * v.size() < box_pixels || v.size() < 3) return {};
  if (b.integers) {
    const double range = double(b.hi) - double(b.lo);
    if (range < 4.0 * double(v.size()) + 1024.0) {
      std::vector<std::uint32_t> count(std::size_t(range) + 1, 0);
      const float base = b.lo;
      for (float x : v) ++count[std::size_t(x - base)];
      return estimate_sample(HistogramSample(base, std::move(count)), p);
    }
  }
  return estimate_sample(SortedSample(v, b.integers), p);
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


}  // namespace

BackgroundMap estimate_background_mesh(const ImageF& img, const BackgroundMapParams& p) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  const int W = img.width(), H = img.height(), B = p.box_px;
  BackgroundMap out;
  out.box_px = B;
  out.nx = (W - 1) / B + 1;
  out.ny = (H - 1) / B + 1;
  const int nx = out.nx, ny = out.ny;
  std::vector<BoxEstimate> est(std::size_t(nx) * std::size_t(ny));
  std::vector<std::size_t> nonfinite(est.size(), 0);
  starsim::parallel_for(0, nx * ny, [&](int k) {
    const int bx = k % nx, by = k / nx;
    const int x0 = bx * B, y0 = by * B, w = std::min(B, W - x0), h = std::min(B, H - y0);
    BoxSample b;
    b.v.resize(std::size_t(w) * std::size_t(h));
    for (int y = y0; y < y0 + h; ++y)
      std::copy(img.row(y) + x0, img.row(y) + x0 + w, b.v.begin() + std::ptrdiff_t(y - y0) * w);
    // Branch-free statistics of the box (vectorised): all finite, range, all integers.
    bool finite = true, integers = true;
    float lo = b.lo, hi = b.hi;
    for (const float q : b.v) {
      finite &= (q - q) == 0.0f;  // NaN and infinities give NaN
      lo = std::min(lo, q);
      hi = std::max(hi, q);
      const float a = std::fabs(q);
      integers &= a >= 8388608.0f || (a + 8388608.0f) - 8388608.0f == a;  // 2^23: round to nearest integer
    }
    if (!finite) {  // the rare box with dead or masked pixels
      std::size_t n = 0;
      integers = true;
      lo = std::numeric_limits<float>::infinity();
      hi = -lo;
      for (const float q : b.v) {
        if (!std::isfinite(q)) continue;
        b.v[n++] = q;
        lo = std::min(lo, q);
        hi = std::max(hi, q);
        integers = integers && is_integer(q);
      }
      nonfinite[std::size_t(k)] = b.v.size() - n;
      b.v.resize(n);
    }
    b.lo = lo;
    b.hi = hi;
    b.integers = integers;
    est[std::size_t(k)] = estimate_box(b, std::size_t(w) * std::size_t(h), p);
  });
  for (std::size_t c : nonfinite) out.nonfinite_px += c;
  // Bad boxes take their nearest good box's values.
  std::vector<double> level(est.size()), rms(est.size());
  bool any = false;
  for (const auto& e : est) any = any || e.good;
  if (!any) throw std::invalid_argument("no background box has enough finite pixels (is the frame all inf or NaN?)");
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
  // Bicubic splines: natural splines along y through each mesh column; the
  // row splines along x are made per row by background_row().
  out.frame = img.window();
  out.node_x.resize(static_cast<std::size_t>(nx));
  out.node_y.resize(static_cast<std::size_t>(ny));
  for (int i = 0; i < nx; ++i) out.node_x[std::size_t(i)] = i * B + 0.5 * (std::min(B, W - i * B) - 1);
  for (int j = 0; j < ny; ++j) out.node_y[std::size_t(j)] = j * B + 0.5 * (std::min(B, H - j * B) - 1);
  for (int map = 0; map < 2; ++map) {
    const std::vector<double>& mesh = map == 0 ? out.mesh_level : out.mesh_rms;
    auto& cm = map == 0 ? out.col_m_level : out.col_m_rms;
    cm.resize(static_cast<std::size_t>(nx));
    std::vector<double> col(static_cast<std::size_t>(ny));
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j < ny; ++j) col[std::size_t(j)] = mesh[std::size_t(j * nx + i)];
      cm[std::size_t(i)] = spline_second(out.node_y, col);
    }
  }
  return out;
}

BackgroundRow::BackgroundRow(const BackgroundMap& m, int y) : m_(&m) {
  const int nx = m.nx, ny = m.ny;
  // The natural spline along y of every mesh column, at y (the end intervals'
  // cubics continue beyond the outer nodes): the interval and its weights
  // depend on y only.
  const auto& t = m.node_y;
  std::size_t k = 0;
  double a = 1, b = 0, c = 0;
  if (ny > 1) {
    k = std::size_t(std::upper_bound(t.begin(), t.end(), double(y)) - t.begin());
    k = std::clamp<std::size_t>(k, 1, std::size_t(ny) - 1) - 1;
    const double h = t[k + 1] - t[k];
    a = (t[k + 1] - y) / h;
    b = 1 - a;
    c = h * h / 6;
  }
  for (int map = 0; map < 2; ++map) {
    const std::vector<double>& mesh = map == 0 ? m.mesh_level : m.mesh_rms;
    const auto& cm = map == 0 ? m.col_m_level : m.col_m_rms;
    auto& node = node_[map];
    node.resize(static_cast<std::size_t>(nx));
    for (int i = 0; i < nx; ++i) {
      if (ny == 1) {
        node[std::size_t(i)] = mesh[std::size_t(i)];
        continue;
      }
      const double y0 = mesh[k * std::size_t(nx) + std::size_t(i)], y1 = mesh[(k + 1) * std::size_t(nx) + std::size_t(i)];
      const auto& mm = cm[std::size_t(i)];
      node[std::size_t(i)] = a * y0 + b * y1 + ((a * a * a - a) * mm[k] + (b * b * b - b) * mm[k + 1]) * c;
    }
    m2_[map] = spline_second(m.node_x, node);
  }
}

void BackgroundRow::eval(int x0, int n, float* level, float* rms) const {
  const std::size_t nx = std::size_t(m_->nx);
  const auto& tx = m_->node_x;
  for (int map = 0; map < 2; ++map) {
    float* dst = map == 0 ? level : rms;
    if (!dst) continue;
    const auto &node = node_[map], &mx = m2_[map];
    if (nx == 1) {
      for (int i = 0; i < n; ++i) dst[i] = float(node[0]);
      continue;
    }
    // spline_at along the row as a cubic in u = x - t[k] per interval (the end
    // intervals' cubics continue beyond the outer nodes):
    // c0 = y_k, c1 = (y_k+1 - y_k)/h - h (2 m_k + m_k+1)/6, c2 = m_k/2, c3 = (m_k+1 - m_k)/(6 h).
    int i = 0;
    for (std::size_t k = 0; k + 1 < nx && i < n; ++k) {
      const double end = k + 2 == nx ? std::numeric_limits<double>::infinity() : tx[k + 1];
      const double h = tx[k + 1] - tx[k];
      const double c0 = node[k], c1 = (node[k + 1] - node[k]) / h - h * (2 * mx[k] + mx[k + 1]) / 6,
                   c2 = mx[k] / 2, c3 = (mx[k + 1] - mx[k]) / (6 * h);
      int stop = n;
      if (end < double(x0) + n) stop = std::max(i, int(std::ceil(end - x0)));
      for (; i < stop; ++i) {
        const double u = double(x0 + i) - tx[k];
        dst[i] = float(c0 + u * (c1 + u * (c2 + u * c3)));
      }
    }
  }
}

void background_row(const BackgroundMap& m, int y, int x0, int n, float* level, float* rms) {
  BackgroundRow(m, y).eval(x0, n, level, rms);
}

BackgroundMap estimate_background_map(const ImageF& img, const BackgroundMapParams& p) {
  BackgroundMap out = estimate_background_mesh(img, p);
  out.level = ImageF(img.window());
  out.rms = ImageF(img.window());
  starsim::parallel_for(0, img.height(), [&](int y) { background_row(out, y, 0, img.width(), out.level.row(y), out.rms.row(y)); });
  return out;
}

}  // namespace starsim::analysis
