// Reproducibility: identical bytes for any thread count, any window and with
// or without precomputed fixed patterns; different seeds and frames differ.
#include <catch2/catch.hpp>

#include <tbb/task_arena.h>

#include <cstring>

#include "starsim/detector/detector.h"

using namespace starsim;
using namespace starsim::detector;

namespace {

// Every stage on, a frame width that is not a multiple of the 64-pixel segments.
DetectorParams full_chain() {
  DetectorParams p;
  p.sensor.width_px = 333;
  p.sensor.height_px = 270;
  p.response.fill_x = 0.8;
  p.response.placement = FillPlacement::InsensitiveLeft;
  p.response.prnu_rms = 0.01;
  p.dark.dark_current_e_per_s = 40;
  p.dark.dsnu_e_per_s = 8;
  p.dark.hot_pixel_fraction = 0.002;
  p.dark.hot_pixel_rate_e_per_s = 2000;
  p.noise.background_e_per_px_s = 150;
  p.noise.read_noise_e = 6;
  p.full_well.full_well_e = 30000;
  p.adc.gain_e_per_dn = 3;
  p.adc.bias_dn = 80;
  p.adc.adc_bits = 12;
  return p;
}

// Stars of 10 .. 1e5 e- (some saturating), on a zero background.
ImageD scene(const Window& w) {
  ImageD e(w);
  const double stars[][3] = {{40.3, 50.7, 1e5}, {200.1, 120.9, 3e3}, {300.5, 250.2, 10}, {120, 200, 4e4}};
  for (int y = 0; y < w.height; ++y)
    for (int x = 0; x < w.width; ++x)
      for (const auto& s : stars) {
        const double dx = w.x0 + x - s[0], dy = w.y0 + y - s[1];
        e(x, y) += s[2] / (2 * M_PI * 1.5 * 1.5) * std::exp(-(dx * dx + dy * dy) / (2 * 1.5 * 1.5));
      }
  return e;
}

bool same_bytes(const ImageF& a, const ImageF& b) {
  return a.window() == b.window() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("Same seed gives identical bytes on 1 and 2 threads", "[detector][determinism]") {
  for (bool bloom : {false, true}) {
    DetectorParams p = full_chain();
    p.full_well.blooming = bloom;
    const Detector det(p);
    const ImageD e = scene(det.frame());
    ImageF one, two;
    tbb::task_arena(1).execute([&] { one = det.expose(e, 0.5, 2024, 3); });
    tbb::task_arena(2).execute([&] { two = det.expose(e, 0.5, 2024, 3); });
    CHECK(same_bytes(one, two));
    ImageD m1, m2;
    tbb::task_arena(1).execute([&] { m1 = det.mean_electrons(e, 0.5, 2024); });
    tbb::task_arena(2).execute([&] { m2 = det.mean_electrons(e, 0.5, 2024); });
    CHECK(std::memcmp(m1.data(), m2.data(), m1.size() * sizeof(double)) == 0);
  }
}

TEST_CASE("Different seeds and different frames give different noise", "[detector][determinism]") {
  const Detector det(full_chain());
  const ImageD e = scene(det.frame());
  const ImageF a = det.expose(e, 0.5, 1, 0), b = det.expose(e, 0.5, 2, 0), c = det.expose(e, 0.5, 1, 1);
  std::size_t diff_seed = 0, diff_frame = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff_seed += a.data()[i] != b.data()[i];
    diff_frame += a.data()[i] != c.data()[i];
  }
  // Temporal noise ~ sqrt(95 + 36) / 3 = 3.8 DN: nearly all pixels differ.
  CHECK(diff_seed > a.size() * 8 / 10);
  CHECK(diff_frame > a.size() * 8 / 10);
  CHECK(same_bytes(a, det.expose(e, 0.5, 1, 0)));
}

TEST_CASE("A window exposure equals the full-frame exposure at the same pixels",
          "[detector][determinism]") {
  const Detector det(full_chain());
  const ImageF full = det.expose(scene(det.frame()), 0.5, 99, 4);
  const FixedPattern fp = det.fixed_pattern(99, det.frame());
  const Window windows[] = {{37, 41, 70, 45}, {0, 0, 1, 1}, {300, 230, 33, 40}, {5, 100, 200, 3}};
  for (const Window& w : windows) {
    const ImageD e = scene(w);
    CHECK(same_bytes(det.expose(e, 0.5, 99, 4), crop(full, w)));
    CHECK(same_bytes(det.expose(e, 0.5, 99, 4, &fp), crop(full, w)));
    const FixedPattern local = det.fixed_pattern(99, w);
    CHECK(same_bytes(det.expose(e, 0.5, 99, 4, &local), crop(full, w)));
  }
  // A pattern for another seed or a smaller window is refused.
  const ImageD e = scene({37, 41, 70, 45});
  CHECK_THROWS_AS(det.expose(e, 0.5, 98, 4, &fp), std::invalid_argument);
  const FixedPattern small = det.fixed_pattern(99, {40, 41, 60, 45});
  CHECK_THROWS_AS(det.expose(e, 0.5, 99, 4, &small), std::invalid_argument);
}
