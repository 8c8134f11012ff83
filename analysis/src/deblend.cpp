// Multi-threshold deblending (deblend.h; Bertin & Arnouts 1996, sec. 3.3).
#include "starsim/analysis/deblend.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "starsim/core/error.h"

namespace starsim::analysis {

void DeblendParams::validate() const {
  require(nthresh >= 1 && nthresh <= 1024, "nthresh", "must be in 1..1024 (1 = no deblending)");
  require(min_cont >= 0.0 && min_cont <= 1.0, "min_cont", "must be in [0, 1]");
  require(min_area_px >= 1, "min_area_px", "must be >= 1");
}

namespace {

class Splitter {
 public:
  Splitter(std::span<const BlobPixel> px, double t0, const DeblendParams& p) : px_(px), p_(p) {
    x0_ = y0_ = std::numeric_limits<int>::max();
    int x1 = std::numeric_limits<int>::min(), y1 = x1;
    double peak = -std::numeric_limits<double>::infinity();
    for (const auto& q : px) {
      x0_ = std::min(x0_, q.x);
      y0_ = std::min(y0_, q.y);
      x1 = std::max(x1, q.x);
      y1 = std::max(y1, q.y);
      peak = std::max(peak, q.detect);
      total_detect_ += q.detect;
    }
    w_ = x1 - x0_ + 1;
    h_ = y1 - y0_ + 1;
    grid_.assign(std::size_t(w_) * std::size_t(h_), -1);
    for (std::size_t i = 0; i < px.size(); ++i) grid_[cell(px[i].x, px[i].y)] = int(i);
    stamp_.assign(px.size(), 0);
    seen_.assign(px.size(), 0);
    levels_.resize(std::size_t(p.nthresh));
    for (int i = 0; i < p.nthresh; ++i) levels_[std::size_t(i)] = t0 * std::pow(peak / t0, double(i) / p.nthresh);
    can_split_ = peak > t0 && p.nthresh > 1;
  }

  // Kernels (pixel index lists) of the sources.
  std::vector<std::vector<int>> run(int& split_level) {
    std::vector<int> all(px_.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = int(i);
    std::vector<std::vector<int>> kernels;
    if (can_split_) split(all, 0, kernels);
    if (kernels.size() < 2) return {all};
    split_level = first_split_;
    return kernels;
  }

 private:
  std::size_t cell(int x, int y) const { return std::size_t(y - y0_) * std::size_t(w_) + std::size_t(x - x0_); }

  // Connected parts (8-neighbours) of the pixels of `node` above `t`.
  std::vector<std::vector<int>> parts(const std::vector<int>& node, double t) {
    ++tick_;
    for (int i : node)
      if (px_[std::size_t(i)].detect > t) stamp_[std::size_t(i)] = tick_;
    std::vector<std::vector<int>> out;
    for (int i : node) {
      if (stamp_[std::size_t(i)] != tick_ || seen_[std::size_t(i)] == tick_) continue;
      std::vector<int> part{i};
      seen_[std::size_t(i)] = tick_;
      for (std::size_t k = 0; k < part.size(); ++k) {
        const BlobPixel& q = px_[std::size_t(part[k])];
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = q.x + dx, y = q.y + dy;
            if ((dx == 0 && dy == 0) || x < x0_ || y < y0_ || x >= x0_ + w_ || y >= y0_ + h_) continue;
            const int j = grid_[cell(x, y)];
            if (j < 0 || stamp_[std::size_t(j)] != tick_ || seen_[std::size_t(j)] == tick_) continue;
            seen_[std::size_t(j)] = tick_;
            part.push_back(j);
          }
      }
      out.push_back(std::move(part));
    }
    return out;
  }

  // A branch is a source if it holds min_area_px pixels and its detect values
  // above its level t sum to more than min_cont of the blob's (SExtractor's
  // parcelout: fdflux - dthresh * fdnpix > mincont * fdflux of the blob).
  bool significant(const std::vector<int>& part, double t) const {
    if (int(part.size()) < p_.min_area_px) return false;
    double f = 0;
    for (int i : part) f += px_[std::size_t(i)].detect - t;
    return f > p_.min_cont * total_detect_;
  }

  // Walks up the levels above `from` on `node` (a part at level `from`).
  void split(std::vector<int> node, int from, std::vector<std::vector<int>>& kernels) {
    const std::vector<int> kernel = node;
    for (int i = from + 1; i < p_.nthresh; ++i) {
      auto ps = parts(node, levels_[std::size_t(i)]);
      std::vector<std::vector<int>> keep;
      for (auto& q : ps)
        if (significant(q, levels_[std::size_t(i)])) keep.push_back(std::move(q));
      if (keep.size() >= 2) {
        if (first_split_ == 0 || i < first_split_) first_split_ = i;
        for (auto& q : keep) split(std::move(q), i, kernels);
        return;
      }
      if (keep.empty()) break;
      node = std::move(keep.front());
    }
    kernels.push_back(kernel);
  }

  std::span<const BlobPixel> px_;
  const DeblendParams& p_;
  int x0_ = 0, y0_ = 0, w_ = 0, h_ = 0;
  double total_detect_ = 0;
  std::vector<int> grid_, stamp_, seen_;
  int tick_ = 0;
  std::vector<double> levels_;
  bool can_split_ = false;
  int first_split_ = 0;
};

}  // namespace

DeblendResult deblend(std::span<const BlobPixel> pixels, double threshold, const DeblendParams& p) {
  p.validate();
  require(std::isfinite(threshold) && threshold > 0.0, "threshold", "must be > 0");
  DeblendResult r;
  r.owner.assign(pixels.size(), 0);
  if (pixels.empty()) return r;
  Splitter s(pixels, threshold, p);
  int level = 0;
  auto kernels = s.run(level);
  if (kernels.size() < 2) return r;

  // Sources in the order of their brightest pixel (then raster position).
  auto brightest = [&](const std::vector<int>& k) {
    int best = k.front();
    for (int i : k) {
      const auto &a = pixels[std::size_t(i)], &b = pixels[std::size_t(best)];
      if (a.detect > b.detect || (a.detect == b.detect && (a.y < b.y || (a.y == b.y && a.x < b.x)))) best = i;
    }
    return best;
  };
  std::vector<int> top(kernels.size());
  for (std::size_t k = 0; k < kernels.size(); ++k) top[k] = brightest(kernels[k]);
  std::vector<std::size_t> order(kernels.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto &pa = pixels[std::size_t(top[a])], &pb = pixels[std::size_t(top[b])];
    if (pa.detect != pb.detect) return pa.detect > pb.detect;
    return pa.y != pb.y ? pa.y < pb.y : pa.x < pb.x;
  });

  // Each kernel's flux-weighted Gaussian (B&A 1996 sec. 3.3).
  struct Gauss {
    double flux, mx, my, ixx, iyy, ixy, norm;
  };
  std::vector<Gauss> g(kernels.size());
  constexpr int kFree = -1;
  std::vector<int> owner(pixels.size(), kFree);
  for (std::size_t r2 = 0; r2 < order.size(); ++r2) {
    const auto& k = kernels[order[r2]];
    double sw = 0, sx = 0, sy = 0, f = 0;
    for (int i : k) {
      const auto& q = pixels[std::size_t(i)];
      owner[std::size_t(i)] = int(r2);
      f += q.flux;
      const double w = std::max(q.flux, 0.0);
      sw += w;
      sx += w * q.x;
      sy += w * q.y;
    }
    const bool weighted = sw > 0;
    if (!weighted) sw = double(k.size());
    double mx = 0, my = 0;
    for (int i : k) {
      const auto& q = pixels[std::size_t(i)];
      const double w = weighted ? std::max(q.flux, 0.0) : 1.0;
      mx += w * q.x;
      my += w * q.y;
    }
    mx /= sw;
    my /= sw;
    double xx = 0, yy = 0, xy = 0;
    for (int i : k) {
      const auto& q = pixels[std::size_t(i)];
      const double w = weighted ? std::max(q.flux, 0.0) : 1.0;
      xx += w * (q.x - mx) * (q.x - mx);
      yy += w * (q.y - my) * (q.y - my);
      xy += w * (q.x - mx) * (q.y - my);
    }
    xx = xx / sw + 1.0 / 12.0;
    yy = yy / sw + 1.0 / 12.0;
    xy /= sw;
    const double det = xx * yy - xy * xy;
    g[r2] = {std::max(f, 1e-30), mx, my, yy / det, xx / det, -xy / det,
             std::max(f, 1e-30) / (2.0 * std::numbers::pi * std::sqrt(det))};
  }
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    if (owner[i] != kFree) continue;
    const auto& q = pixels[i];
    int best = 0;
    double best_lp = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < g.size(); ++k) {
      const double dx = q.x - g[k].mx, dy = q.y - g[k].my;
      const double lp = std::log(g[k].norm) - 0.5 * (g[k].ixx * dx * dx + g[k].iyy * dy * dy + 2 * g[k].ixy * dx * dy);
      if (lp > best_lp) {
        best_lp = lp;
        best = int(k);
      }
    }
    owner[i] = best;
  }
  r.sources = int(kernels.size());
  r.owner = std::move(owner);
  r.split_level = level;
  return r;
}

}  // namespace starsim::analysis
