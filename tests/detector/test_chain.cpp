// Chain stages with exact answers: full-well and ADC saturation, rounding,
// bias, clipping at 0, blooming (charge conservation, column trail).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "detector_test_helpers.h"
#include "starsim/detector/detector.h"

using namespace starsim;
using namespace starsim::detector;

namespace {

DetectorParams small(int w = 64, int h = 64) {
  DetectorParams p;
  p.sensor.width_px = w;
  p.sensor.height_px = h;
  return p;
}

DetectorParams noiseless(int w = 64, int h = 64) {
  DetectorParams p = small(w, h);
  p.noise.shot_noise = false;
  return p;
}

double sum(const ImageD& im) { return std::accumulate(im.data(), im.data() + im.size(), 0.0); }

}  // namespace

TEST_CASE("Saturation: electrons clip at full well, DN at 2^bits - 1", "[detector][chain]") {
  DetectorParams p = small();
  p.full_well.full_well_e = 1000;
  const ImageD bright(64, 64, 5000.0);
  {
    const Detector det(p);  // shot noise on, read noise 0, gain 1, 16 bit
    const ImageF f = det.expose(bright, 0.1, 1, 0);
    for (float v : f.pixels()) REQUIRE(v == 1000.0f);
    CHECK(det.saturation_dn() == 1000.0);
    CHECK(det.mean_electrons(bright, 0.1, 1)(3, 3) == 1000.0);
  }
  p.adc.gain_e_per_dn = 0.1;  // 1000 e- -> 10000 DN > 4095
  p.adc.adc_bits = 12;
  p.noise.read_noise_e = 20;
  const Detector det(p);
  const ImageF f = det.expose(bright, 0.1, 1, 0);
  for (float v : f.pixels()) REQUIRE(v == 4095.0f);
  CHECK(det.saturation_dn() == 4095.0);
}

TEST_CASE("8-bit output never exceeds 255 and is integer", "[detector][chain]") {
  DetectorParams p = small();
  p.adc.adc_bits = 8;
  p.adc.gain_e_per_dn = 4;
  p.adc.bias_dn = 10;
  p.noise.read_noise_e = 30;
  p.noise.background_e_per_px_s = 20;
  const Detector det(p);
  ImageD ramp(64, 64);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) ramp(x, y) = 20.0 * (x + 64 * y);  // 0 .. 82k e-
  int at_max = 0;
  for (std::uint32_t frame = 0; frame < 4; ++frame) {
    const ImageF f = det.expose(ramp, 1.0, 9, frame);
    for (float v : f.pixels()) {
      REQUIRE(v >= 0.0f);
      REQUIRE(v <= 255.0f);
      REQUIRE(v == std::floor(v));
      at_max += v == 255.0f;
    }
  }
  CHECK(at_max > 0);
}

TEST_CASE("Quantisation rounds to the nearest DN (10.4 -> 10, 10.6 -> 11, half up)",
          "[detector][chain]") {
  const Detector det(noiseless(6, 1));
  ImageD e(6, 1);
  const double in[6] = {10.4, 10.6, 10.5, 0.4, 0.6, 65534.6};
  const float out[6] = {10, 11, 11, 0, 1, 65535};
  for (int i = 0; i < 6; ++i) e(i, 0) = in[i];
  const ImageF f = det.expose(e, 0.0, 3, 0);
  const ImageF g = det.noise_free_dn(e, 0.0, 3);
  for (int i = 0; i < 6; ++i) {
    CHECK(f(i, 0) == out[i]);
    CHECK(g(i, 0) == out[i]);
  }
}

TEST_CASE("Bias offsets the DN and negative excursions clip at 0", "[detector][chain]") {
  DetectorParams p = noiseless();
  p.adc.bias_dn = 100;
  p.adc.gain_e_per_dn = 2;
  {
    const Detector det(p);
    const ImageF f = det.expose(ImageD(64, 64, 30.0), 0.0, 1, 0);  // 100 + 30 / 2
    for (float v : f.pixels()) REQUIRE(v == 115.0f);
  }
  // Zero bias with read noise: half the pixels would go negative; they read 0.
  p.adc.bias_dn = 0;
  p.noise.read_noise_e = 10;
  const Detector det(p);
  const ImageF f = det.expose(ImageD(64, 64, 0.0), 0.0, 1, 0);
  const auto zeros = std::count(f.data(), f.data() + f.size(), 0.0f);
  // P(DN = 0) = P(e/2 < 0.5) = Phi(0.1) = 0.54; 4096 pixels: 0.54 +- 0.008.
  CHECK(std::abs(double(zeros) / 4096.0 - 0.5398) < 0.04);
  CHECK(*std::min_element(f.data(), f.data() + f.size()) == 0.0f);
}

TEST_CASE("No pixel of a flat frame lies beyond the pixel-count-corrected z bound",
          "[detector][chain]") {
  // Shot + read noise on a flat field: each pixel is DN = 100 + (Poisson(400) + N(0, 8^2)) / 2,
  // sd = sqrt(400 + 64) / 2 = 10.77 DN. For N = 65536 pixels and a family-wise
  // false-alarm rate of 1e-4 the two-sided per-pixel bound is z = 6.06
  // (Sidak: 1 - (1 - 1e-4)^(1/N) = 1.5e-9); +0.5 DN for the rounding. A broken
  // tail (ziggurat or PTRS slow path) shows up as a far outlier.
  DetectorParams p = small(256, 256);
  p.noise.read_noise_e = 8;
  p.adc.gain_e_per_dn = 2;
  p.adc.bias_dn = 100;
  const Detector det(p);
  const double mean = 100 + 400 / 2.0, sd = std::sqrt(400.0 + 64.0) / 2.0;
  for (std::uint32_t frame = 0; frame < 3; ++frame) {
    const ImageF f = det.expose(ImageD(256, 256, 400.0), 1.0, 21, frame);
    double worst = 0;
    for (float v : f.pixels()) worst = std::max(worst, std::abs(v - mean));
    INFO("frame " << frame << ": largest deviation " << worst / sd << " sd");
    CHECK(worst < 6.06 * sd + 0.5);
    // ... and the frame is not too narrow either: the largest of 65536 |z| is about 4.5.
    CHECK(worst > 3.5 * sd);
  }
}

TEST_CASE("Blooming conserves charge and spreads it along the column only", "[detector][chain]") {
  DetectorParams p = noiseless();
  p.full_well.full_well_e = 1000;
  p.full_well.blooming = true;
  const Detector det(p);
  ImageD star(64, 64, 0.0);
  star(20, 30) = 40000.0;
  star(21, 30) = 5500.5;
  const ImageD m = det.mean_electrons(star, 0.0, 1);
  CHECK(sum(m) == Approx(45500.5).epsilon(1e-12));
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      REQUIRE(m(x, y) <= 1000.0);
      if (x != 20 && x != 21) REQUIRE(m(x, y) == 0.0);
    }
  // Column 20: excess 39000, 19500 each way: 19 full wells and 500 e- on
  // each side of row 30, so rows 11..49 are full and rows 10 and 50 hold 500.
  int full = 0;
  for (int y = 0; y < 64; ++y) full += m(20, y) == 1000.0;
  CHECK(full == 39);
  for (int y = 11; y <= 49; ++y) REQUIRE(m(20, y) == 1000.0);
  CHECK(m(20, 10) == 500.0);
  CHECK(m(20, 50) == 500.0);
  // Column 21: 5.5005 wells: 5 full pixels and the remainder shared at both ends.
  double col21 = 0;
  for (int y = 0; y < 64; ++y) col21 += m(21, y);
  CHECK(col21 == Approx(5500.5).epsilon(1e-12));
  // Without blooming the same star is clipped: charge is lost.
  DetectorParams q = p;
  q.full_well.blooming = false;
  CHECK(sum(Detector(q).mean_electrons(star, 0.0, 1)) == 2000.0);
}

TEST_CASE("Blooming with shot noise moves whole electrons and loses only what reaches the edge",
          "[detector][chain]") {
  DetectorParams p = small();
  p.full_well.full_well_e = 1000;
  p.full_well.blooming = true;
  DetectorParams unclipped = p;
  unclipped.full_well.full_well_e = std::numeric_limits<double>::infinity();
  unclipped.full_well.blooming = false;
  ImageD star(64, 64, 0.0);
  star(10, 40) = 30000.0;  // 30 wells: the trail stays inside the frame
  star(50, 2) = 20000.0;   // near row 0: part of the upward half is lost
  const Detector det(p), ref(unclipped);
  const ImageF f = det.expose(star, 0.0, 5, 0), r = ref.expose(star, 0.0, 5, 0);
  // Same Poisson draws (same words): column 10 keeps every electron.
  double fc = 0, rc = 0;
  for (int y = 0; y < 64; ++y) {
    fc += f(10, y);
    rc += r(10, y);
  }
  CHECK(fc == rc);
  for (float v : f.pixels()) {
    REQUIRE(v <= 1000.0f);
    REQUIRE(v == std::floor(v));
  }
  // Column 50: excess E = n - 1000; floor(E/2) goes up, where rows 1 and 0
  // take 2000 e- and the rest leaves the frame; E - floor(E/2) stays below.
  double f50 = 0;
  for (int y = 0; y < 64; ++y) f50 += f(50, y);
  const double E = r(50, 2) - 1000.0;
  CHECK(f(50, 0) == 1000.0f);
  CHECK(f(50, 1) == 1000.0f);
  CHECK(f50 == 1000.0 + 2000.0 + (E - std::floor(E / 2)));
}

TEST_CASE("Blooming switched on without saturated pixels changes nothing", "[detector][chain]") {
  DetectorParams p = small();
  p.full_well.full_well_e = 5000;
  p.noise.read_noise_e = 4;
  p.noise.background_e_per_px_s = 30;
  ImageD star(64, 64, 0.0);
  star(10, 10) = 2000;
  DetectorParams b = p;
  b.full_well.blooming = true;
  const ImageF f = Detector(p).expose(star, 1.0, 7, 3), g = Detector(b).expose(star, 1.0, 7, 3);
  REQUIRE(f.size() == g.size());
  CHECK(std::equal(f.data(), f.data() + f.size(), g.data()));
}

TEST_CASE("bloom_column splits the excess in halves and fills nearest pixels first",
          "[detector][chain]") {
  double col[7] = {0, 0, 500, 3300, 900, 0, 0};
  int work[2 * (7 + 2)];
  bloom_column(col, 1, 7, 1000, true, work);
  // Excess 2300: 1150 up (fills row 2 with 500, row 1 with 650), 1150 down (row 4 100, row 5 1000, row 6 50).
  const double want[7] = {0, 650, 1000, 1000, 1000, 1000, 50};
  for (int i = 0; i < 7; ++i) CHECK(col[i] == want[i]);
  double edge[3] = {0, 3500, 0};  // 2500 excess, 1250 each way: 250 lost at each edge
  int w2[2 * 5];
  bloom_column(edge, 1, 3, 1000, true, w2);
  CHECK(edge[0] == 1000);
  CHECK(edge[1] == 1000);
  CHECK(edge[2] == 1000);
  double odd[3] = {0, 1001, 0};  // integer split: 0 up, 1 down
  bloom_column(odd, 1, 3, 1000, true, w2);
  CHECK(odd[0] == 0);
  CHECK(odd[2] == 1);
}
