// Segmentation: threshold + 8-connected components (OpenCV), area limits, flags.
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

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "starsim/core/error.h"

namespace starsim::analysis {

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
  if (img.empty()) throw std::invalid_argument("segment: empty image");
  return segment(img, p, estimate_background(img, p.background), frame);
}

Segmentation segment(const ImageF& img, const SegmentParams& p, const Background& bg,
                     const Window& frame) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("segment: empty image");
  Segmentation out;
  out.background = bg;
  out.threshold_dn =
      p.threshold_mode == ThresholdMode::Fixed ? p.threshold_dn : bg.level_dn + p.k_sigma * bg.sigma_dn;
  const double thr = out.threshold_dn;

  const int W = img.width(), H = img.height();
  cv::Mat mask(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const float* src = img.row(y);
    auto* dst = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) dst[x] = src[x] >= thr ? 255 : 0;
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);

  // Per-label sums in one pass over the labelled image (label 0 = background).
  struct Acc {
    double peak = -std::numeric_limits<double>::infinity(), flux = 0, sx = 0, sy = 0, sw = 0;
    int px = 0, py = 0, nsat = 0;
  };
  std::vector<Acc> acc(std::size_t(std::max(n, 1)));
  for (int y = 0; y < H; ++y) {
    const float* src = img.row(y);
    const int* lab = labels.ptr<int>(y);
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
      const double v = f - bg.level_dn;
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
    const int area = stats.at<int>(l, cv::CC_STAT_AREA);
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
    const int left = stats.at<int>(l, cv::CC_STAT_LEFT), top = stats.at<int>(l, cv::CC_STAT_TOP);
    const int bw = stats.at<int>(l, cv::CC_STAT_WIDTH), bh = stats.at<int>(l, cv::CC_STAT_HEIGHT);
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

Window centroid_window(const Blob& b, int half_width_px) {
  if (half_width_px <= 0) return b.bbox;
  return {b.peak_x - half_width_px, b.peak_y - half_width_px, 2 * half_width_px + 1,
          2 * half_width_px + 1};
}

}  // namespace starsim::analysis
