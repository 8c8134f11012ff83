// Fixed patterns (PRNU, DSNU, hot pixels): identical in every frame and in
// any window, different from pixel to pixel, with the rms that was set;
// dark current doubles every doubling_K.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <set>

#include "detector_test_helpers.h"
#include "starsim/detector/detector.h"

using namespace starsim;
using namespace starsim::detector;

namespace {

constexpr int kSide = 256;  // N = 65536

DetectorParams noiseless() {
  DetectorParams p;
  p.sensor.width_px = kSide;
  p.sensor.height_px = kSide;
  p.noise.shot_noise = false;
  return p;
}

}  // namespace

TEST_CASE("PRNU: gains are a fixed pattern with the set rms, the same in every frame",
          "[detector][fixed_pattern]") {
  DetectorParams p = noiseless();
  p.response.prnu_rms = 0.02;
  const Detector det(p);
  const ImageD flat(kSide, kSide, 1000.0);
  const ImageD m = det.mean_electrons(flat, 0.0, 77);
  std::vector<double> g(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) g[i] = m.data()[i] / 1000.0;
  const auto s = test::moments(g.begin(), g.end());
  // mean 1 +- 0.02/256 (5 sigma: 4e-4); rms: relative se 1/sqrt(2N) = 0.28 %, 2 % is 7 sigma.
  CHECK(std::abs(s.mean - 1.0) < 5 * 0.02 / kSide);
  CHECK(std::abs(std::sqrt(s.var) / 0.02 - 1.0) < 0.02);
  CHECK(std::set<double>(g.begin(), g.end()).size() > m.size() * 9 / 10);  // per pixel
  // Same gains in every frame and from the precomputed pattern.
  const FixedPattern fp = det.fixed_pattern(77, det.frame());
  for (int y = 0; y < kSide; y += 17)
    for (int x = 0; x < kSide; x += 13) REQUIRE(fp.gain(x, y) == float(g[std::size_t(y * kSide + x)]));
  const ImageF a = det.expose(flat, 0.0, 77, 0), b = det.expose(flat, 0.0, 77, 9),
               c = det.expose(flat, 0.0, 77, 9, &fp);
  CHECK(std::equal(a.data(), a.data() + a.size(), b.data()));
  CHECK(std::equal(a.data(), a.data() + a.size(), c.data()));
  // Another seed gives another pattern.
  CHECK(det.mean_electrons(flat, 0.0, 78)(5, 5) != m(5, 5));
}

TEST_CASE("PRNU multiplies sky background electrons like star electrons but not dark current",
          "[detector][fixed_pattern]") {
  DetectorParams p = noiseless();
  p.response.prnu_rms = 0.02;
  p.noise.background_e_per_px_s = 1000.0;  // 100 e- in 0.1 s
  const Detector det(p);
  const ImageD none(kSide, kSide, 0.0), star(kSide, kSide, 100.0);
  const double t = 0.1;
  // Background alone equals the same number of star electrons, pixel by pixel.
  const ImageD a = det.mean_electrons(none, t, 5), b = det.mean_electrons(star, 0.0, 5);
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a.data()[i] - b.data()[i]));
  CHECK(worst < 1e-9);
  const auto s = test::moments(a);
  CHECK(std::abs(std::sqrt(s.var) / (0.02 * 100.0) - 1.0) < 0.02);  // rms 2 e-, as set (7 sigma)
  // Dark current carries no PRNU: a uniform dark rate stays uniform.
  DetectorParams q = noiseless();
  q.response.prnu_rms = 0.02;
  q.dark.dark_current_e_per_s = 1000.0;
  const ImageD d = Detector(q).mean_electrons(none, t, 5);
  CHECK(test::moments(d).var == Approx(0.0).margin(1e-18));
  CHECK(d(3, 4) == Approx(100.0));
  // With shot noise the frame is consistent with the same means, whether the
  // pattern is precomputed or computed on the fly.
  DetectorParams r = p;
  r.noise.shot_noise = true;
  const Detector dr(r);
  const FixedPattern fp = dr.fixed_pattern(5, dr.frame());
  const ImageF x = dr.expose(none, t, 5, 1), y = dr.expose(none, t, 5, 1, &fp);
  CHECK(std::equal(x.data(), x.data() + x.size(), y.data()));
}

TEST_CASE("DSNU: dark rates are a fixed pattern with the set rms and mean", "[detector][fixed_pattern]") {
  DetectorParams p = noiseless();
  p.dark.dark_current_e_per_s = 100;
  p.dark.dsnu_e_per_s = 5;  // clip at 0 is 20 sigma away
  const Detector det(p);
  const ImageD dark(kSide, kSide, 0.0);
  const ImageD m = det.mean_electrons(dark, 2.0, 3);  // 2 s: 200 +- 10 e-
  const auto s = test::moments(m);
  // mean: se 10/256 = 0.04 e-, 5 sigma; rms: relative se 0.28 %, 2 % is 7 sigma.
  CHECK(std::abs(s.mean - 200.0) < 5 * 10.0 / kSide);
  CHECK(std::abs(std::sqrt(s.var) / 10.0 - 1.0) < 0.02);
  const FixedPattern fp = det.fixed_pattern(3, det.frame());
  CHECK(fp.gain.empty());
  CHECK(fp.dark_e_per_s(17, 101) == float(p.dark.pixel_rate_e_per_s(3, p.sensor.pixel_index(17, 101))));
  CHECK(double(fp.dark_e_per_s(17, 101)) * 2.0 == Approx(m(17, 101)).epsilon(1e-12));
  // Identical in every frame (noise off) and on the fly vs precomputed.
  const ImageF a = det.expose(dark, 2.0, 3, 1), b = det.expose(dark, 2.0, 3, 2, &fp);
  CHECK(std::equal(a.data(), a.data() + a.size(), b.data()));
}

TEST_CASE("Hot pixels: the set fraction, at fixed places, with the extra rate", "[detector][fixed_pattern]") {
  DetectorParams p = noiseless();
  p.dark.dark_current_e_per_s = 1;
  p.dark.hot_pixel_fraction = 0.01;
  p.dark.hot_pixel_rate_e_per_s = 500;
  const Detector det(p);
  const ImageD dark(kSide, kSide, 0.0);
  const ImageD m = det.mean_electrons(dark, 1.0, 11);
  std::set<std::size_t> hot;
  for (std::size_t i = 0; i < m.size(); ++i) {
    REQUIRE((m.data()[i] == 1.0 || m.data()[i] == 501.0));
    if (m.data()[i] == 501.0) hot.insert(i);
  }
  // Binomial(65536, 0.01): 655 +- 25.5; 5 sigma.
  CHECK(std::abs(double(hot.size()) - 655.36) < 5 * 25.5);
  // Same places in every frame; other places for another seed.
  const ImageD m2 = det.mean_electrons(dark, 1.0, 11);
  for (std::size_t i : hot) REQUIRE(m2.data()[i] == 501.0);
  const ImageD other = det.mean_electrons(dark, 1.0, 12);
  int same = 0;
  for (std::size_t i : hot) same += other.data()[i] == 501.0;
  CHECK(same < int(hot.size()) / 10);  // independent: about 1 % overlap
  // With shot noise the hot pixels stand out in every frame.
  DetectorParams q = p;
  q.noise.shot_noise = true;
  const Detector noisy(q);
  for (std::uint32_t frame : {0u, 5u}) {
    const ImageF f = noisy.expose(dark, 1.0, 11, frame);
    // 501 +- 22.4 e-; 6 sigma below: with ~1300 pixel tests the family-wise
    // false-alarm probability is ~1e-6 (Bonferroni).
    for (std::size_t i : hot) REQUIRE(f.data()[i] > 501.0 - 6.0 * std::sqrt(501.0));
  }
}

TEST_CASE("Dark current doubles every doubling_K", "[detector][fixed_pattern]") {
  DarkParams d;
  d.dark_current_e_per_s = 10;
  d.doubling_K = 6.5;
  CHECK(d.temperature_factor() == 1.0);  // temperature not modelled
  d.temperature_K = d.reference_temperature_K + 6.5;
  CHECK(d.temperature_factor() == Approx(2.0).epsilon(1e-15));
  d.temperature_K = d.reference_temperature_K - 13.0;
  CHECK(d.temperature_factor() == Approx(0.25).epsilon(1e-15));
  DetectorParams p = noiseless();
  p.dark = d;
  p.dark.temperature_K = p.dark.reference_temperature_K + 2 * 6.5;
  const ImageD m = Detector(p).mean_electrons(ImageD(8, 8, 0.0, 100, 100), 1.0, 1);
  CHECK(m(0, 0) == Approx(40.0).epsilon(1e-14));
}
