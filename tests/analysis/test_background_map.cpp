// Background and noise maps on a mesh (analysis/background_map.h) against
// frames whose background is known.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "starsim/analysis/background_map.h"
#include "starsim/analysis/segment.h"
#include "starsim/core/error.h"
#include "starsim/core/rng.h"

using namespace starsim;
using namespace starsim::analysis;

namespace {

// A smooth background (gradient, curvature) plus Gaussian noise of sigma, optionally rounded to integers.
double truth(int x, int y) { return 200.0 + 0.02 * x - 0.015 * y + 2e-5 * (x - 150.0) * (x - 150.0); }

ImageF frame(int W, int H, double sigma, bool integers, std::uint64_t seed) {
  ImageF img(W, H, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      CounterRng r(seed, Stream::User, 0, std::uint64_t(y) * std::uint64_t(W) + std::uint64_t(x));
      const double v = truth(x, y) + sigma * r.normal();
      img.row(y)[x] = float(integers ? std::round(v) : v);
    }
  return img;
}

}  // namespace

TEST_CASE("the mesh background follows a smooth background within 0.25 sigma and its noise within 6%",
          "[background_map]") {
  const double sigma = 4.0;
  const ImageF img = frame(320, 256, sigma, false, 5);
  BackgroundMapParams p;
  p.filter_boxes = 1;  // no filter: the box estimates and the splines alone (the filter is checked below)
  const BackgroundMap m = estimate_background_map(img, p);
  CHECK(m.nx == 5);
  CHECK(m.ny == 4);
  double worst = 0, rms_worst = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      worst = std::max(worst, std::fabs(m.level.row(y)[x] - truth(x, y)));
      // SExtractor's rms is the sigma of the 3-sigma-clipped sample: 0.986 sigma for a normal.
      rms_worst = std::max(rms_worst, std::fabs(m.rms.row(y)[x] / (0.986 * sigma) - 1.0));
    }
  INFO("largest level error " << worst / sigma << " sigma, rms error " << rms_worst);
  CHECK(worst < 0.25 * sigma);
  CHECK(rms_worst < 0.06);  // the corners extrapolate the mesh's own 1% scatter
}

TEST_CASE("on integer DN the mesh level is not quantised to 1 DN (grouped median)", "[background_map]") {
  const double sigma = 1.5, level = 100.3;
  ImageF img(256, 256, 0.0f);
  for (std::size_t i = 0; i < img.size(); ++i) {
    CounterRng r(17, Stream::User, 0, i);
    img.data()[i] = float(std::round(level + sigma * r.normal()));
  }
  const BackgroundMap m = estimate_background_map(img, {});
  double worst = 0, mean = 0;
  for (std::size_t i = 0; i < img.size(); ++i) {
    worst = std::max(worst, double(std::fabs(m.level.data()[i] - level)));
    mean += (m.level.data()[i] - level) / double(img.size());
  }
  INFO("level error: mean " << mean << " DN, largest " << worst << " DN");
  CHECK(std::fabs(mean) < 0.05);  // a plain median would sit on 100, 0.3 DN off everywhere
  CHECK(worst < 0.25);            // the unfiltered corner boxes' own scatter
  CHECK(m.global_rms == Approx(0.986 * std::sqrt(sigma * sigma + 1.0 / 12)).epsilon(0.03));
}

TEST_CASE("the mesh background ignores stars and fills boxes without data from their neighbours",
          "[background_map]") {
  const ImageF clean = frame(256, 256, 3.0, false, 9);
  ImageF img = clean;
  for (int k = 0; k < 40; ++k) {  // bright compact sources on 2% of the pixels
    const int cx = 8 + (k * 37) % 240, cy = 8 + (k * 53) % 240;
    for (int y = cy - 3; y <= cy + 3; ++y)
      for (int x = cx - 3; x <= cx + 3; ++x)
        img.row(y)[x] += 5000.0f * float(std::exp(-0.5 * ((x - cx) * (x - cx) + (y - cy) * (y - cy))));
  }
  for (int y = 0; y < 64; ++y)  // one box without a finite pixel
    for (int x = 64; x < 128; ++x) img.row(y)[x] = std::numeric_limits<float>::quiet_NaN();
  const BackgroundMap m = estimate_background_map(img, {}), ref = estimate_background_map(clean, {});
  double worst = 0;
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) worst = std::max(worst, double(std::fabs(m.level.row(y)[x] - ref.level.row(y)[x])));
  INFO("largest change from the stars and the empty box: " << worst / 3.0 << " sigma");
  CHECK(worst < 0.3 * 3.0);
  CHECK(m.global_rms == Approx(ref.global_rms).epsilon(0.03));
}

TEST_CASE("bad mesh parameters are refused by name", "[background_map][errors]") {
  BackgroundMapParams p;
  p.box_px = 2;
  CHECK_THROWS_AS(p.validate(), ParamError);
  p = {};
  p.filter_boxes = 2;
  CHECK_THROWS_WITH(p.validate(), Catch::Matchers::Contains("filter_boxes"));
  CHECK_THROWS_AS(estimate_background_map(ImageF(), {}), std::invalid_argument);
}

TEST_CASE("on a strong gradient, segmentation on the mesh map finds every star and nothing else, one level cannot",
          "[background_map][segment]") {
  // Background from 100 to 250 DN across 512 px (stray light), noise 5 DN, 25 stars of peak 60 DN (12 sigma);
  // 32 px boxes, so the gradient inside a box (9 DN) adds little to its rms.
  const int W = 512, H = 256;
  ImageF img(W, H, 0.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      CounterRng r(23, Stream::User, 0, std::uint64_t(y) * W + std::uint64_t(x));
      img.row(y)[x] = float(100.0 + 150.0 * x / W + 5.0 * r.normal());
    }
  std::vector<std::pair<double, double>> stars;
  for (int k = 0; k < 25; ++k) {
    const double cx = 20.3 + 19.0 * k, cy = 30.7 + (k * 71) % 190;
    stars.emplace_back(cx, cy);
    for (int y = int(cy) - 6; y <= int(cy) + 6; ++y)
      for (int x = int(cx) - 6; x <= int(cx) + 6; ++x)
        img.row(y)[x] += float(60.0 * std::exp(-0.5 * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (1.2 * 1.2)));
  }
  SegmentParams p;
  p.k_sigma = 5;
  p.min_area_px = 3;
  BackgroundMapParams bp;
  bp.box_px = 32;
  const Segmentation s = segment(img, p, estimate_background_map(img, bp));
  int found = 0;
  for (const auto& [cx, cy] : stars)
    for (const auto& b : s.blobs)
      if (std::hypot(b.x - cx, b.y - cy) < 1.0) {
        ++found;
        break;
      }
  CHECK(found == 25);
  CHECK(s.blobs.size() == 25);
  // One global level and noise (the gradient counts as noise) loses most stars.
  const Segmentation g = segment(img, p);
  INFO("one level: " << g.blobs.size() << " blobs");
  CHECK(g.blobs.size() < 10);
}
