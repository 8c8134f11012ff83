// Source extraction (analysis/extract.h) and deblending (deblend.h) on frames
// made here from pixel-integrated Gaussians, whose truth and noise are known.
#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "starsim/analysis/crb.h"
#include "starsim/analysis/deblend.h"
#include "starsim/analysis/extract.h"
#include "starsim/core/error.h"
#include "test_centroid_helpers.h"

using namespace starsim;
using namespace starsim::analysis;
using namespace starsim::analysis::test;

namespace {

struct Star {
  double x, y, flux_e;
};

// Expected electrons: stars of Gaussian sigma `s` on a flat sky of `sky_e` per pixel.
ImageD scene(int W, int H, const std::vector<Star>& stars, double s, double sky_e) {
  ImageD mu(W, H, sky_e);
  for (const auto& st : stars) {
    const Window w = Window{int(st.x) - 8, int(st.y) - 8, 18, 18}.intersect(mu.window());
    const ImageD m = star_model(w, st.x, st.y, st.flux_e, s);
    for (int j = 0; j < w.height; ++j)
      for (int i = 0; i < w.width; ++i) mu(w.x0 + i, w.y0 + j) += m(i, j);
  }
  return mu;
}

// The camera of these tests: 2 e-/DN (0.5 DN/e-), 100 DN offset, 5 e- read noise.
TestCamera camera(int W) {
  TestCamera c;
  c.gain_dn_per_e = 0.5;
  c.offset_dn = 100.0;
  c.read_noise_e = 5.0;
  c.frame_width = W;
  return c;
}

ExtractParams params() {
  ExtractParams p;
  p.gain_e_per_dn = 2.0;
  p.background.box_px = 32;
  return p;
}

// The source nearest (x, y) within r px, or nullptr.
const Source* nearest(const Extraction& ex, double x, double y, double r = 1.5) {
  const Source* best = nullptr;
  double d = r;
  for (const auto& s : ex.sources)
    if (std::hypot(s.x - x, s.y - y) < d) {
      d = std::hypot(s.x - x, s.y - y);
      best = &s;
    }
  return best;
}

std::vector<Star> grid_stars(int n_side, int step, double flux_e, std::uint64_t seed) {
  std::vector<Star> v;
  for (int j = 0; j < n_side; ++j)
    for (int i = 0; i < n_side; ++i) {
      CounterRng r(seed, Stream::User, 1, std::uint64_t(j * n_side + i));
      v.push_back({step * (i + 0.5) + r.uniform() - 0.5, step * (j + 0.5) + r.uniform() - 0.5, flux_e});
    }
  return v;
}

}  // namespace

TEST_CASE("extract finds every star of a synthetic frame, nothing else, with honest uncertainties", "[extract]") {
  const int W = 384, H = 384;
  const auto stars = grid_stars(8, 48, 3000.0, 5);
  const ImageF img = noisy_frame(scene(W, H, stars, 1.0, 50.0), camera(W), 11, 0);
  const Extraction ex = extract(img, params());
  CHECK(ex.sources.size() == stars.size());
  CHECK(ex.deblended_blobs == 0);
  std::vector<double> zx, zy;
  for (const auto& st : stars) {
    const Source* s = nearest(ex, st.x, st.y);
    REQUIRE(s);
    CHECK(s->flags == 0);
    CHECK(s->centroid.ok());
    zx.push_back((s->x - st.x) / s->sigma_x);
    zy.push_back((s->y - st.y) / s->sigma_y);
    // Isophotal flux: the light above the threshold isophote, most of the 1500 DN (noise 40 DN).
    CHECK(s->flux_dn > 0.85 * 1500.0);
    CHECK(s->flux_dn < 1.1 * 1500.0);
  }
  // The pulls of 64 stars: mean 0 and spread 1 when the reported sigmas are right
  // (the bounds hold 64 draws of a unit normal with room for 4-sigma sampling noise).
  INFO("pulls x: mean " << mean_of(zx) << " sd " << std_of(zx) << "; y: " << mean_of(zy) << " sd " << std_of(zy));
  CHECK(std::abs(mean_of(zx)) < 0.5);
  CHECK(std::abs(mean_of(zy)) < 0.5);
  CHECK(std_of(zx) > 0.65);
  CHECK(std_of(zx) < 1.35);
  CHECK(std_of(zy) > 0.65);
  CHECK(std_of(zy) < 1.35);
  // Sources come brightest first, numbered in that order.
  for (std::size_t i = 0; i < ex.sources.size(); ++i) {
    CHECK(ex.sources[i].id == int(i));
    if (i) CHECK(ex.sources[i - 1].flux_dn >= ex.sources[i].flux_dn);
  }
}

TEST_CASE("extracted positions of isolated faint stars reach the Cramer-Rao bound within 10%", "[extract][crb]") {
  // 16 stars of 800 e- (sigma 1 px, sky 50 e-, read 5 e-) in 60 noise realisations: 1920 errors per axis, so
  // the RMS over the bound is known to 2.3% (1 sigma); the bound is the joint one (flux, width, sky unknown).
  const int W = 256, H = 256;
  const auto stars = grid_stars(4, 64, 800.0, 9);
  const ImageD mu = scene(W, H, stars, 1.0, 50.0);
  std::vector<double> crb(stars.size());
  for (std::size_t k = 0; k < stars.size(); ++k) {
    CrbParams c;
    c.flux_e = 800.0;
    c.sigma_px = 1.0;
    c.background_e = 50.0;
    c.read_noise_e = 5.0;
    c.x_px = stars[k].x;
    c.y_px = stars[k].y;
    const auto r = cramer_rao_bound(c);
    crb[k] = std::sqrt(0.5 * (r.sigma_x_joint_px * r.sigma_x_joint_px + r.sigma_y_joint_px * r.sigma_y_joint_px));
  }
  double s2 = 0, reported = 0;
  int n = 0, missed = 0;
  for (std::uint32_t f = 0; f < 60; ++f) {
    const Extraction ex = extract(noisy_frame(mu, camera(W), 21, f), params());
    for (std::size_t k = 0; k < stars.size(); ++k) {
      const Source* s = nearest(ex, stars[k].x, stars[k].y);
      if (!s) {
        ++missed;
        continue;
      }
      const double ex_ = (s->x - stars[k].x) / crb[k], ey = (s->y - stars[k].y) / crb[k];
      s2 += ex_ * ex_ + ey * ey;
      reported += 0.5 * (s->sigma_x + s->sigma_y) / crb[k];
      n += 2;
    }
  }
  const double ratio = std::sqrt(s2 / n), rep = reported / (n / 2);
  INFO("RMS error / CRB = " << ratio << ", reported sigma / CRB = " << rep << ", missed " << missed);
  CHECK(missed == 0);
  CHECK(ratio > 0.9);
  CHECK(ratio < 1.1);
  CHECK(rep > 0.9);
  CHECK(rep < 1.1);
}

TEST_CASE("close pairs are deblended into two sources at their positions, unresolved ones stay one", "[extract][deblend]") {
  const int W = 320, H = 96;
  // Pairs 4, 5, 6 and 8 px apart along x, the second star at half the flux; one pair 1 px apart.
  std::vector<Star> stars;
  const double seps[] = {4.0, 5.0, 6.0, 8.0};
  for (int k = 0; k < 4; ++k) {
    const double x = 40.3 + 64 * k, y = 48.4;
    stars.push_back({x, y, 20000.0});
    stars.push_back({x + seps[k], y + 0.3, 10000.0});
  }
  const ImageF img = noisy_frame(scene(W, H, stars, 0.9, 50.0), camera(W), 3, 0);
  const Extraction ex = extract(img, params());
  // 4 px apart the fainter star's branch above the saddle of the filtered image (sigma 1.27 px) holds
  // fewer than min_area_px pixels, so whether it splits depends on the noise (as in SExtractor).
  CHECK(ex.deblended_blobs >= 3);
  for (int k = 1; k < 4; ++k) {
    const Star &a = stars[std::size_t(2 * k)], &b = stars[std::size_t(2 * k + 1)];
    const Source *sa = nearest(ex, a.x, a.y, 0.5), *sb = nearest(ex, b.x, b.y, 0.5);
    INFO("separation " << seps[k] << " px");
    REQUIRE(sa);
    REQUIRE(sb);
    CHECK(sa != sb);
    CHECK((sa->flags & kSourceDeblended) != 0);
    CHECK(sa->blob == sb->blob);
    CHECK(sa->blob_sources == 2);
    // The neighbour's wing under a source's own pixels biases it towards the neighbour, least when far.
    CHECK(std::hypot(sa->x - a.x, sa->y - a.y) < 0.08);
    CHECK(std::hypot(sb->x - b.x, sb->y - b.y) < 0.1);
    CHECK(sa->flux_dn > sb->flux_dn);
  }
  // Without deblending every pair is one source.
  ExtractParams p = params();
  p.deblend.nthresh = 1;
  CHECK(extract(img, p).sources.size() == 4);
  // 1 px apart: one source at the pair's light centroid.
  const ImageF one = noisy_frame(scene(128, 64, {{60.2, 30.1, 20000.0}, {61.2, 30.1, 10000.0}}, 0.9, 50.0), camera(128), 4, 0);
  const Extraction e1 = extract(one, params());
  REQUIRE(e1.sources.size() == 1);
  CHECK(e1.sources[0].x == Approx(60.2 + 1.0 / 3.0).margin(0.05));
}

TEST_CASE("deblending splits at a saddle above min_cont and never below it", "[deblend]") {
  // Two peaks on one blob: detect values 100 and 40 with a saddle at 5; threshold 2.
  std::vector<BlobPixel> px;
  for (int x = 0; x < 21; ++x) {
    const double v = 100.0 * std::exp(-0.5 * (x - 5) * (x - 5) / 4.0) + 40.0 * std::exp(-0.5 * (x - 15) * (x - 15) / 4.0);
    for (int y = 0; y < 3; ++y) px.push_back({x, y, v, v});
  }
  DeblendParams p;
  p.min_area_px = 3;
  const auto r = deblend(px, 2.0, p);
  REQUIRE(r.sources == 2);
  CHECK(r.split_level > 0);
  // The brighter peak is source 0; each pixel goes to its side of the saddle.
  for (std::size_t i = 0; i < px.size(); ++i) CHECK(r.owner[i] == (px[i].x <= 10 ? 0 : 1));
  p.min_cont = 0.5;  // the fainter branch holds 29% of the flux
  CHECK(deblend(px, 2.0, p).sources == 1);
  p.min_cont = 0.005;
  p.nthresh = 1;
  CHECK(deblend(px, 2.0, p).sources == 1);
  p.nthresh = 32;
  p.min_area_px = 40;  // branches smaller than min_area are not sources
  CHECK(deblend(px, 2.0, p).sources == 1);
}

TEST_CASE("extract flags saturated and edge sources and does not depend on the thread count", "[extract]") {
  const int W = 200, H = 200;
  std::vector<Star> stars = {{100.2, 100.7, 2e5}, {1.2, 60.5, 5000.0}, {60.4, 150.3, 5000.0}};
  ImageF img = noisy_frame(scene(W, H, stars, 1.0, 50.0), camera(W), 8, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) img(x, y) = std::min(img(x, y), 4095.f);
  ExtractParams p = params();
  p.saturation_dn = 4095.0;
  const Extraction a = extract(img, p);
  REQUIRE(a.sources.size() == 3);
  CHECK((a.sources[0].flags & kSourceSaturated) != 0);
  const Source* edge = nearest(a, 1.2, 60.5);
  REQUIRE(edge);
  CHECK((edge->flags & kSourceFrameEdge) != 0);
  CHECK(describe_source_flags(edge->flags) == "frame edge");
  Extraction b;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    b = extract(img, p);
  }
  REQUIRE(b.sources.size() == a.sources.size());
  for (std::size_t i = 0; i < a.sources.size(); ++i) {
    CHECK(a.sources[i].x == b.sources[i].x);
    CHECK(a.sources[i].y == b.sources[i].y);
    CHECK(a.sources[i].flux_dn == b.sources[i].flux_dn);
  }
}

TEST_CASE("bad extraction parameters are refused by name", "[extract][errors]") {
  auto refuses = [](auto change, const char* key) {
    ExtractParams p;
    change(p);
    try {
      p.validate();
      FAIL("accepted");
    } catch (const ParamError& e) {
      CHECK(e.key() == key);
    }
  };
  refuses([](ExtractParams& p) { p.k_sigma = 0; }, "k_sigma");
  refuses([](ExtractParams& p) { p.filter_fwhm_px = -1; }, "filter_fwhm_px");
  refuses([](ExtractParams& p) { p.min_area_px = 0; }, "min_area_px");
  refuses([](ExtractParams& p) { p.deblend.nthresh = 0; }, "nthresh");
  refuses([](ExtractParams& p) { p.deblend.min_cont = 2; }, "min_cont");
  refuses([](ExtractParams& p) { p.gain_e_per_dn = -1; }, "gain_e_per_dn");
  refuses([](ExtractParams& p) { p.background.box_px = 0; }, "box_px");
  refuses(
      [](ExtractParams& p) {
        p.threshold_mode = ThresholdMode::Fixed;
        p.threshold_dn = 0;
      },
      "threshold_dn");
  CHECK_THROWS_AS(extract(ImageF(), ExtractParams{}), std::invalid_argument);
}
