// Background level and noise of a frame by iterative kappa-sigma clipping.
//   name            unit  default
//   estimator       -     median (median | mean | mode)
//   clip_sigma      -     3
//   border_px       px    0 (whole image)
//   max_iterations  -     10
//   max_samples     -     262144 (0 = all pixels)
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "starsim/analysis/segment.h"
#include "starsim/core/error.h"

namespace starsim::analysis {

BackgroundEstimator parse_background_estimator(const std::string& s) {
  if (s == "median") return BackgroundEstimator::Median;
  if (s == "mean") return BackgroundEstimator::Mean;
  if (s == "mode") return BackgroundEstimator::Mode;
  throw ParamError("estimator", "'" + s + "' is not one of median, mean, mode");
}

void BackgroundParams::validate() const {
  require(std::isfinite(clip_sigma) && clip_sigma >= 1.0, "clip_sigma", "must be >= 1");
  require(border_px >= 0, "border_px", "must be >= 0 (0 = whole image)");
  require(max_iterations >= 1, "max_iterations", "must be >= 1");
}

namespace {

// Ratio std(truncated) / std for a normal clipped symmetrically at +-k sigma:
// sqrt(1 - 2 k phi(k) / (2 Phi(k) - 1)) (Johnson, Kotz & Balakrishnan 1994, ch. 13).
double truncation_factor(double k) {
  const double phi = std::exp(-0.5 * k * k) * 0.39894228040143267794;
  const double mass = std::erf(k * 0.70710678118654752440);
  return std::sqrt(1.0 - 2.0 * k * phi / mass);
}

}  // namespace

Background estimate_background(const ImageF& img, const BackgroundParams& p) {
  p.validate();
  if (img.empty()) throw std::invalid_argument("the image is empty");
  const int W = img.width(), H = img.height();
  const int b = p.border_px;
  auto in_region = [&](int x, int y) {
    return b == 0 || x < b || y < b || x >= W - b || y >= H - b;
  };
  const std::size_t count =
      (b == 0 || 2 * b >= W || 2 * b >= H)
          ? img.size()
          : img.size() - std::size_t(W - 2 * b) * std::size_t(H - 2 * b);
  // Regular grid subsample (every step-th column of every step-th row) above max_samples.
  int step = 1;
  while (p.max_samples > 0 && count / (std::size_t(step) * std::size_t(step)) > p.max_samples) ++step;
  std::vector<float> v;
  v.reserve(count / (std::size_t(step) * std::size_t(step)) + std::size_t(W + H));
  for (int y = 0; y < H; y += step) {
    const float* row = img.row(y);
    for (int x = 0; x < W; x += step)
      if (in_region(x, y) && std::isfinite(row[x])) v.push_back(row[x]);
  }
  if (v.empty()) throw std::invalid_argument("no finite pixel in the background region");

  // Sort once; every clipped sample is then a range [lo, hi) of v, with its
  // median read off directly and its mean and variance from prefix sums
  // (taken relative to the overall median to avoid cancellation).
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  const double ref = v[n / 2];
  std::vector<double> s1(n + 1, 0.0), s2(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = double(v[i]) - ref;
    s1[i + 1] = s1[i] + d;
    s2[i + 1] = s2[i] + d * d;
  }
  double centre = 0.0, mean = 0.0, sd = 0.0;
  auto stats = [&](std::size_t lo, std::size_t hi) {
    const std::size_t m = hi - lo;
    centre = (m % 2 == 1) ? v[lo + m / 2] : 0.5 * (double(v[lo + m / 2 - 1]) + double(v[lo + m / 2]));
    const double sum = s1[hi] - s1[lo], sumsq = s2[hi] - s2[lo];
    mean = ref + sum / double(m);
    const double var = m > 1 ? (sumsq - sum * sum / double(m)) / double(m - 1) : 0.0;
    sd = std::sqrt(std::max(var, 0.0));
  };
  std::size_t lo = 0, hi = n;
  stats(lo, hi);
  double sigma = sd;  // first pass: unclipped sample
  const double tf = truncation_factor(p.clip_sigma);
  Background bg;
  for (int it = 1; it <= p.max_iterations; ++it) {
    bg.iterations = it;
    const double a = centre - p.clip_sigma * sigma, c = centre + p.clip_sigma * sigma;
    const std::size_t l2 = std::size_t(
        std::lower_bound(v.begin(), v.end(), a, [](float x, double t) { return double(x) < t; }) -
        v.begin());
    const std::size_t nhi = std::size_t(
        std::upper_bound(v.begin(), v.end(), c, [](double t, float x) { return t < double(x); }) -
        v.begin());
    if (nhi <= l2) break;
    const bool same = (l2 == lo && nhi == hi);
    lo = l2;
    hi = nhi;
    stats(lo, hi);
    sigma = sd / tf;  // std of a +-k sigma clipped normal is tf * sigma
    if (same) break;
  }
  bg.npix = hi - lo;
  bg.sigma_dn = sigma;
  switch (p.estimator) {
    case BackgroundEstimator::Median: bg.level_dn = centre; break;
    case BackgroundEstimator::Mean: bg.level_dn = mean; break;
    case BackgroundEstimator::Mode:
      // SExtractor (Bertin & Arnouts 1996): mode = 2.5 median - 1.5 mean unless
      // the distribution is strongly skewed, then the median.
      bg.level_dn = (sigma > 0.0 && std::abs(mean - centre) / sigma < 0.3)
                        ? 2.5 * centre - 1.5 * mean
                        : centre;
      break;
  }
  return bg;
}

}  // namespace starsim::analysis
