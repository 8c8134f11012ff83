// Segmentation: threshold + 8-connected components, area limits, flags.
//   name            unit  default
//   threshold_mode  -     sigma (fixed | sigma)
//   threshold_dn    DN    0
//   k_sigma         -     5
//   min_area_px     px    3
//   max_area_px     px    0 (no limit)
//   saturation_dn   DN    +inf
#include "starsim/analysis/segment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <vector>

#include "starsim/core/error.h"

namespace starsim::analysis {

namespace {

// 8-connected components of the pixels at or above `thr`: the classic two
// passes with union-find (Rosenfeld & Pfaltz 1966; Wu, Otoo & Suzuki 2009),
// labels 1..n-1 numbered in raster order of each component's first pixel,
// 0 = background. Returns n (the number of labels including the background).
struct Component {
  int area = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // bounding box [x0, x1] x [y0, y1]
};

template <class Above>
int label_components(const ImageF& img, const Above& above, std::vector<int>& lab, std::vector<Component>& comp) {
  const int W = img.width(), H = img.height();
  lab.assign(std::size_t(W) * std::size_t(H), 0);
  std::vector<int> parent{0};
  auto find = [&](int a) {
    while (parent[std::size_t(a)] != a) a = parent[std::size_t(a)] = parent[std::size_t(parent[std::size_t(a)])];
    return a;
  };
  auto unite = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);
    return std::min(a, b);
  };
  for (int y = 0; y < H; ++y) {
    const float* src = img.row(y);
    int* row = lab.data() + std::size_t(y) * std::size_t(W);
    const int* up = y > 0 ? row - W : nullptr;
    for (int x = 0; x < W; ++x) {
      if (!above(x, y, src[x])) continue;
      int l = 0;
      auto join = [&](int n) {
        if (n) l = l ? unite(l, n) : find(n);
      };
      if (x > 0) join(row[x - 1]);
      if (up) {
        if (x > 0) join(up[x - 1]);
        join(up[x]);
        if (x + 1 < W) join(up[x + 1]);
      }
      if (!l) {
        l = int(parent.size());
        parent.push_back(l);
      }
      row[x] = l;
    }
  }
  // Final labels in raster order of first appearance, and the statistics.
  std::vector<int> final_of(parent.size(), 0);
  comp.assign(1, Component{});
  for (int y = 0; y < H; ++y) {
    int* row = lab.data() + std::size_t(y) * std::size_t(W);
    for (int x = 0; x < W; ++x) {
      if (!row[x]) continue;
      const int r = find(row[x]);
      int& f = final_of[std::size_t(r)];
      if (!f) {
        f = int(comp.size());
        comp.push_back({0, x, y, x, y});
      }
      row[x] = f;
      Component& c = comp[std::size_t(f)];
      ++c.area;
      c.x0 = std::min(c.x0, x);
      c.x1 = std::max(c.x1, x);
      c.y1 = y;  // rows are visited in order
    }
  }
  return int(comp.size());
}

}  // namespace

ThresholdMode parse_threshold_mode(const std::string& s) {
  if (s == "fixed") return ThresholdMode::Fixed;
  if (s == "sigma") return ThresholdMode::Sigma;
  throw ParamError("threshold_mode", "'" + s + "' is not one of fixed, sigma");
}

void SegmentParams::validate() const {
  if (threshold_mode == ThresholdMode::Fixed)
    require(std::isfinite(threshold_dn), "threshold_dn", "must be finite");
  require(std::isfinite(k_sigma) && k_sigma > 0.0, "k_sigma", "must be > 0");
  require(min_area_px >= 1, "min_area_px", "must be >= 1");
  require(max_area_px >= 0, "max_area_px", "must be >= 0 (0 = no limit)");
  require(max_area_px == 0 || max_area_px >= min_area_px, "max_area_px",
          "must be >= min_area_px (or 0 = no limit)");
  require(!std::isnan(saturation_dn), "saturation_dn", "must not be NaN");
  background.validate();
}

Segmentation segment(const ImageF& img, const SegmentParams& p, const Window& frame) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  return segment(img, p, estimate_background(img, p.background), frame);
}

// The segmentation with a per-pixel test `above(x, y, f)` (the threshold) and
// level `level(x, y)` (what flux and barycentre are measured from); x, y are
// indices into img. `out` holds the background and threshold already.
template <class Above, class Level>
Segmentation segment_impl(const ImageF& img, const SegmentParams& p, Segmentation out, const Above& above,
                          const Level& level, const Window& frame) {
  const int W = img.width(), H = img.height();
  std::vector<int> labels;
  std::vector<Component> stats;
  const int n = label_components(img, above, labels, stats);

  // Per-label sums in one pass over the labelled image (label 0 = background).
  struct Acc {
    double peak = -std::numeric_limits<double>::infinity(), flux = 0, sx = 0, sy = 0, sw = 0;
    int px = 0, py = 0, nsat = 0;
  };
  std::vector<Acc> acc(std::size_t(std::max(n, 1)));
  for (int y = 0; y < H; ++y) {
    const float* src = img.row(y);
    const int* lab = labels.data() + std::size_t(y) * std::size_t(W);
    for (int x = 0; x < W; ++x) {
      const int l = lab[x];
      if (l == 0) continue;
      Acc& a = acc[std::size_t(l)];
      const double f = src[x];
      if (f > a.peak) {
        a.peak = f;
        a.px = x;
        a.py = y;
      }
      const double v = f - level(x, y);
      a.flux += v;
      if (v > 0) {
        a.sw += v;
        a.sx += v * x;
        a.sy += v * y;
      }
      if (f >= p.saturation_dn) ++a.nsat;
    }
  }

  const Window fr = frame.empty() ? img.window() : frame;
  const int ox = img.origin_x(), oy = img.origin_y();
  for (int l = 1; l < n; ++l) {
    const Component& c = stats[std::size_t(l)];
    const int area = c.area;
    if (area < p.min_area_px) {
      ++out.rejected_small;
      continue;
    }
    if (p.max_area_px > 0 && area > p.max_area_px) {
      ++out.rejected_large;
      continue;
    }
    const Acc& a = acc[std::size_t(l)];
    Blob b;
    const int left = c.x0, top = c.y0, bw = c.x1 - c.x0 + 1, bh = c.y1 - c.y0 + 1;
    b.bbox = {ox + left, oy + top, bw, bh};
    b.area = area;
    b.peak_dn = a.peak;
    b.peak_x = ox + a.px;
    b.peak_y = oy + a.py;
    b.flux_dn = a.flux;
    if (a.sw > 0) {
      b.x = ox + a.sx / a.sw;
      b.y = oy + a.sy / a.sw;
    } else {
      b.x = ox + a.px;
      b.y = oy + a.py;
    }
    b.n_saturated = a.nsat;
    if (a.nsat > 0) b.flags |= kBlobSaturated;
    if (left == 0 || top == 0 || left + bw == W || top + bh == H) b.flags |= kBlobTouchesWindowEdge;
    if (b.bbox.x0 <= fr.x0 || b.bbox.y0 <= fr.y0 || b.bbox.x1() >= fr.x1() || b.bbox.y1() >= fr.y1())
      b.flags |= kBlobTouchesFrameEdge;
    out.blobs.push_back(b);
  }
  std::stable_sort(out.blobs.begin(), out.blobs.end(),
                   [](const Blob& a, const Blob& b) { return a.flux_dn > b.flux_dn; });
  return out;
}

Segmentation segment(const ImageF& img, const SegmentParams& p, const Background& bg,
                     const Window& frame) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  Segmentation out;
  out.background = bg;
  out.threshold_dn =
      p.threshold_mode == ThresholdMode::Fixed ? p.threshold_dn : bg.level_dn + p.k_sigma * bg.sigma_dn;
  const double thr = out.threshold_dn, lev = bg.level_dn;
  return segment_impl(
      img, p, std::move(out), [thr](int, int, float f) { return f >= thr; }, [lev](int, int) { return lev; }, frame);
}

Segmentation segment(const ImageF& img, const SegmentParams& p, const BackgroundMap& map, const Window& frame) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  if (map.level.window() != img.window() || map.rms.window() != img.window())
    throw std::invalid_argument("segment: the background map is not of this image's window");
  Segmentation out;
  out.background.level_dn = map.global_level;
  out.background.sigma_dn = map.global_rms;
  const bool fixed = p.threshold_mode == ThresholdMode::Fixed;
  out.threshold_dn = map.global_level + (fixed ? p.threshold_dn : p.k_sigma * map.global_rms);
  const double k = p.k_sigma, t = p.threshold_dn;
  const ImageF &lv = map.level, &rms = map.rms;
  auto above = [&](int x, int y, float f) {
    const double l = lv.row(y)[x];
    return fixed ? f - l >= t : f >= l + k * rms.row(y)[x];
  };
  return segment_impl(img, p, std::move(out), above, [&](int x, int y) { return double(lv.row(y)[x]); }, frame);
}

Window centroid_window(const Blob& b, int half_width_px) {
  if (half_width_px <= 0) return b.bbox;
  return {b.peak_x - half_width_px, b.peak_y - half_width_px, 2 * half_width_px + 1,
          2 * half_width_px + 1};
}

}  // namespace starsim::analysis
