// Background estimation and segmentation.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "starsim/analysis/segment.h"
#include "starsim/core/error.h"
#include "starsim/core/rng.h"
#include "test_centroid_helpers.h"

using namespace starsim;
using namespace starsim::analysis;
namespace t = starsim::analysis::test;

namespace {

constexpr int kW = 256, kH = 192;
constexpr double kBg = 100.0, kNoise = 5.0, kSat = 4095.0;

struct TrueStar {
  double x, y, flux, sigma;
};
// A normal star, a saturated one, one on the frame edge, a faint one, and one
// that a test window cuts.
const TrueStar kStars[] = {{60.3, 50.7, 2e4, 1.2},
                           {150.2, 100.4, 5e5, 1.2},
                           {1.2, 120.5, 2e4, 1.2},
                           {200.6, 30.1, 1e4, 1.2},
                           {122.0, 75.0, 2e4, 1.2}};

// Background kBg + normal noise kNoise, the stars, a hot pixel, a 20 x 20
// plateau; clipped at kSat.
ImageF test_frame() {
  ImageD mu(kW, kH, kBg);
  for (const auto& s : kStars) {
    const ImageD st = t::star_model(mu.window(), s.x, s.y, s.flux, s.sigma);
    for (std::size_t i = 0; i < mu.size(); ++i) mu.data()[i] += st.data()[i];
  }
  mu(100, 150) += 2000.0;  // hot pixel
  for (int y = 150; y < 170; ++y)
    for (int x = 220; x < 240; ++x) mu(x, y) += 200.0;  // extended plateau, 400 px
  ImageF img(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      CounterRng rng(7, Stream::Read, 0, std::uint64_t(y) * kW + std::uint64_t(x));
      img(x, y) = float(std::min(mu(x, y) + kNoise * rng.normal(), kSat));
    }
  return img;
}

const Blob* find_blob(const Segmentation& s, double x, double y) {
  for (const Blob& b : s.blobs)
    if (std::abs(b.x - x) < 1.0 && std::abs(b.y - y) < 1.0) return &b;
  return nullptr;
}

SegmentParams params() {
  SegmentParams p;
  p.k_sigma = 5.0;
  p.min_area_px = 3;
  p.max_area_px = 200;
  p.saturation_dn = kSat;
  return p;
}

}  // namespace

TEST_CASE("background estimate is close to the true level and noise despite stars", "[segment]") {
  const ImageF img = test_frame();
  // 49152 pixels: standard error of the median ~ 1.25 * 5 / sqrt(n) = 0.03 DN,
  // of the sigma ~ 5 / sqrt(2 n) = 0.016 DN; tolerances are ~4-5 of those.
  for (auto est : {BackgroundEstimator::Median, BackgroundEstimator::Mean, BackgroundEstimator::Mode}) {
    BackgroundParams p;
    p.estimator = est;
    const Background b = estimate_background(img, p);
    CHECK(std::abs(b.level_dn - kBg) < 0.15);
    CHECK(std::abs(b.sigma_dn - kNoise) < 0.08);
    CHECK(b.npix > std::size_t(0.98 * kW * kH));
  }
}

TEST_CASE("background from the border ignores a bright object that fills the middle", "[segment]") {
  ImageF img(128, 128);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) {
      CounterRng rng(11, Stream::Read, 0, std::uint64_t(y) * 128 + std::uint64_t(x));
      const bool inside = x >= 14 && x < 114 && y >= 14 && y < 114;  // 61% of the frame
      img(x, y) = float(50.0 + (inside ? 30.0 : 0.0) + 2.0 * rng.normal());
    }
  BackgroundParams whole;
  CHECK(std::abs(estimate_background(img, whole).level_dn - 50.0) > 10.0);  // fooled
  BackgroundParams border;
  border.border_px = 10;
  const Background b = estimate_background(img, border);
  CHECK(std::abs(b.level_dn - 50.0) < 0.1);
  CHECK(std::abs(b.sigma_dn - 2.0) < 0.08);
}

TEST_CASE("background noise of integer-valued frames includes the quantisation", "[segment]") {
  ImageF img(200, 200);
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) {
      CounterRng rng(5, Stream::Read, 0, std::uint64_t(y) * 200 + std::uint64_t(x));
      img(x, y) = float(std::round(30.0 + 1.3 * rng.normal()));
    }
  BackgroundParams p;
  p.estimator = BackgroundEstimator::Mean;
  const Background b = estimate_background(img, p);
  // var = 1.3^2 + 1/12 (Sheppard's correction): sigma 1.332.
  CHECK(b.sigma_dn == Approx(std::sqrt(1.69 + 1.0 / 12.0)).epsilon(0.03));
  CHECK(std::abs(b.level_dn - 30.0) < 0.03);
}

TEST_CASE("segmentation finds the stars, flags saturation and edges, applies area limits",
          "[segment]") {
  const ImageF img = test_frame();
  const Segmentation s = segment(img, params());
  CHECK(s.threshold_dn == Approx(s.background.level_dn + 5.0 * s.background.sigma_dn));
  CHECK(s.blobs.size() == 5);
  CHECK(s.rejected_small == 1);  // the hot pixel
  CHECK(s.rejected_large == 1);  // the plateau
  for (const auto& st : kStars) {
    INFO("star at " << st.x << ", " << st.y);
    const Blob* b = find_blob(s, st.x, st.y);
    REQUIRE(b != nullptr);
    CHECK(b->bbox.contains(b->peak_x, b->peak_y));
    CHECK(b->area >= 9);
  }
  const Blob* sat = find_blob(s, 150.2, 100.4);
  REQUIRE(sat);
  CHECK((sat->flags & kBlobSaturated) != 0);
  CHECK(sat->n_saturated >= 4);
  CHECK(sat->peak_dn == kSat);
  CHECK(s.blobs.front().peak_x == sat->peak_x);  // brightest first
  const Blob* edge = find_blob(s, 1.2, 120.5);
  REQUIRE(edge);
  CHECK(edge->bbox.x0 == 0);
  CHECK((edge->flags & kBlobTouchesFrameEdge) != 0);
  CHECK((edge->flags & kBlobTouchesWindowEdge) != 0);
  CHECK((edge->flags & kBlobSaturated) == 0);
  const Blob* normal = find_blob(s, 60.3, 50.7);
  REQUIRE(normal);
  CHECK(normal->flags == 0);
  CHECK(normal->peak_x == 60);
  CHECK(normal->peak_y == 51);
  CHECK(normal->flux_dn == Approx(2e4).epsilon(0.05));  // the isophote misses the faint wings

  // No upper limit: the plateau becomes a sixth blob; min area 1: the hot pixel too.
  SegmentParams p = params();
  p.max_area_px = 0;
  p.min_area_px = 1;
  const Segmentation all = segment(img, p);
  CHECK(all.blobs.size() == 7);
  CHECK(all.rejected_small == 0);
  CHECK(all.rejected_large == 0);
}

TEST_CASE("a fixed DN threshold segments like the equivalent k-sigma threshold", "[segment]") {
  const ImageF img = test_frame();
  const Segmentation k = segment(img, params());
  SegmentParams p = params();
  p.threshold_mode = ThresholdMode::Fixed;
  p.threshold_dn = k.threshold_dn;
  const Segmentation f = segment(img, p);
  CHECK(f.threshold_dn == k.threshold_dn);
  REQUIRE(f.blobs.size() == k.blobs.size());
  for (std::size_t i = 0; i < f.blobs.size(); ++i) CHECK(f.blobs[i].bbox == k.blobs[i].bbox);
  // A threshold above every star finds nothing.
  p.threshold_dn = 5000;
  CHECK(segment(img, p).blobs.empty());
}

TEST_CASE("segmentation of a window reports full-frame positions and window-edge flags",
          "[segment]") {
  const ImageF img = test_frame();
  const SegmentParams p = params();
  const Segmentation full = segment(img, p);
  const Window win{120, 60, 100, 80};  // holds the saturated star; cuts the star at (122, 75)
  const ImageF sub = crop(img, win);
  const Segmentation part = segment(sub, p, full.background, img.window());
  const Blob* a = find_blob(full, 150.2, 100.4);
  const Blob* b = find_blob(part, 150.2, 100.4);
  REQUIRE(a);
  REQUIRE(b);
  CHECK(b->bbox == a->bbox);
  CHECK(b->x == a->x);
  CHECK(b->y == a->y);
  CHECK(b->peak_x == a->peak_x);
  CHECK(b->area == a->area);
  CHECK((b->flags & (kBlobTouchesWindowEdge | kBlobTouchesFrameEdge)) == 0);
  // The star at (122, 75) extends left of x = 120: cut by the window, not by the frame.
  const Blob* cut = nullptr;
  for (const Blob& bl : part.blobs)
    if (bl.bbox.x0 == win.x0 && std::abs(bl.y - 75.0) < 1.5) cut = &bl;
  REQUIRE(cut);
  CHECK((cut->flags & kBlobTouchesWindowEdge) != 0);
  CHECK((cut->flags & kBlobTouchesFrameEdge) == 0);
  const Blob* whole = find_blob(full, 122.0, 75.0);
  REQUIRE(whole);
  CHECK(whole->flags == 0);
}

TEST_CASE("centroid_window is a square around the blob's peak, or its bounding box", "[segment]") {
  Blob b;
  b.bbox = {10, 20, 5, 4};
  b.peak_x = 12;
  b.peak_y = 21;
  CHECK(centroid_window(b, 3) == Window{9, 18, 7, 7});
  CHECK(centroid_window(b, 0) == b.bbox);
}

TEST_CASE("segmentation rejects empty images and invalid parameters", "[segment][errors]") {
  CHECK_THROWS_AS(segment(ImageF{}, SegmentParams{}), std::invalid_argument);
  CHECK_THROWS_AS(estimate_background(ImageF{}), std::invalid_argument);
  auto key_of = [](SegmentParams p) -> std::string {
    try {
      segment(ImageF(8, 8, 1.0f), p);
    } catch (const ParamError& e) {
      return e.key();
    }
    return "(no error)";
  };
  SegmentParams p;
  CHECK(key_of(p) == "(no error)");
  p.min_area_px = 0;
  CHECK(key_of(p) == "min_area_px");
  p = {};
  p.min_area_px = 10;
  p.max_area_px = 5;
  CHECK(key_of(p) == "max_area_px");
  p = {};
  p.k_sigma = 0;
  CHECK(key_of(p) == "k_sigma");
  p = {};
  p.background.clip_sigma = 0.5;
  CHECK(key_of(p) == "clip_sigma");
  CHECK_THROWS_AS(parse_threshold_mode("otsu"), ParamError);
  CHECK(parse_background_estimator("mode") == BackgroundEstimator::Mode);
}

TEST_CASE("8-connected components match a flood fill on random masks: areas, boxes, diagonal links",
          "[segment]") {
  // Random binary images (densities around the percolation threshold make
  // large, tangled components), segmented with a fixed threshold of 0.5 and
  // no area limits, against a plain breadth-first flood fill.
  for (int trial = 0; trial < 6; ++trial) {
    const int W = 37 + 11 * trial, H = 29 + 7 * trial;
    ImageF img(W, H, 0.0f);
    std::uint64_t state = 0x9E3779B97F4A7C15ull * std::uint64_t(trial + 1);
    const double density = 0.2 + 0.08 * trial;
    for (std::size_t i = 0; i < img.size(); ++i) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      img.data()[i] = double(state >> 11) / 9007199254740992.0 < density ? 1.0f + float(i % 7) : 0.0f;
    }
    analysis::SegmentParams p;
    p.threshold_mode = analysis::ThresholdMode::Fixed;
    p.threshold_dn = 0.5;
    p.min_area_px = 1;
    analysis::Background bg;  // level 0
    const analysis::Segmentation s = analysis::segment(img, p, bg, img.window());
    // Flood fill.
    std::vector<int> seen(img.size(), 0);
    std::multiset<std::tuple<int, int, int, int, int>> expect;  // area, x0, y0, w, h
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (img.row(y)[x] < 0.5f || seen[std::size_t(y) * W + x]) continue;
        std::vector<std::pair<int, int>> q{{x, y}};
        seen[std::size_t(y) * W + x] = 1;
        int x0 = x, x1 = x, y0 = y, y1 = y;
        for (std::size_t k = 0; k < q.size(); ++k) {
          const auto [cx, cy] = q[k];
          x0 = std::min(x0, cx), x1 = std::max(x1, cx), y0 = std::min(y0, cy), y1 = std::max(y1, cy);
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int nx = cx + dx, ny = cy + dy;
              if (nx < 0 || ny < 0 || nx >= W || ny >= H || img.row(ny)[nx] < 0.5f) continue;
              if (seen[std::size_t(ny) * W + nx]) continue;
              seen[std::size_t(ny) * W + nx] = 1;
              q.emplace_back(nx, ny);
            }
        }
        expect.insert({int(q.size()), x0, y0, x1 - x0 + 1, y1 - y0 + 1});
      }
    std::multiset<std::tuple<int, int, int, int, int>> got;
    for (const auto& b : s.blobs) got.insert({b.area, b.bbox.x0, b.bbox.y0, b.bbox.width, b.bbox.height});
    INFO("trial " << trial << ": " << expect.size() << " components");
    CHECK(got == expect);
  }
}
