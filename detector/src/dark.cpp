#include "starsim/detector/dark.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "starsim/core/error.h"
#include "starsim/core/rng.h"
#include "starsim/detector/counter_batch.h"
#include "starsim/detector/sampling.h"

namespace starsim::detector {

void DarkParams::validate() const {
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  require(nonneg(dark_current_e_per_s), "dark_current_e_per_s", "must be finite and >= 0");
  require(nonneg(dsnu_e_per_s), "dsnu_e_per_s", "must be finite and >= 0");
  require(hot_pixel_fraction >= 0.0 && hot_pixel_fraction <= 1.0, "hot_pixel_fraction",
          "must be in [0, 1]");
  require(nonneg(hot_pixel_rate_e_per_s), "hot_pixel_rate_e_per_s", "must be finite and >= 0");
  if (temperature_K)
    require(std::isfinite(*temperature_K) && *temperature_K > 0.0, "temperature_K",
            "must be finite and > 0");
  require(std::isfinite(reference_temperature_K) && reference_temperature_K > 0.0,
          "reference_temperature_K", "must be finite and > 0");
  require(std::isfinite(doubling_K) && doubling_K > 0.0, "doubling_K", "must be finite and > 0");
  require(std::isfinite(temperature_factor()), "temperature_K",
          "dark-current scale 2^((T - T_ref)/doubling_K) overflows");
}

double DarkParams::temperature_factor() const {
  if (!temperature_K) return 1.0;
  return std::exp2((*temperature_K - reference_temperature_K) / doubling_K);
}

namespace {

float rate_from(const DarkParams& d, double z, bool hot, double factor) {
  double rate = d.dark_current_e_per_s;
  if (d.dsnu_e_per_s > 0.0) rate = std::max(0.0, rate + d.dsnu_e_per_s * z);
  if (hot) rate += d.hot_pixel_rate_e_per_s;
  return float(factor * rate);
}

bool is_hot(const DarkParams& d, std::uint32_t w) {
  return d.hot_pixel_fraction > 0.0 && CounterRng::to_open01(w) < d.hot_pixel_fraction;
}

}  // namespace

float DarkParams::pixel_rate_e_per_s(std::uint64_t seed, std::uint64_t pixel) const {
  double z = 0.0;
  if (dsnu_e_per_s > 0.0) {
    const auto b = CounterRng(seed, Stream::Dsnu, 0, pixel).next();
    LazyCounterRng more(seed, Stream::Dsnu, 0, pixel, 1);  // after block 0
    z = StandardNormal()(b[0], more);
  }
  const bool hot = hot_pixel_fraction > 0.0 && is_hot(*this, CounterRng(seed, Stream::HotPixel, 0, pixel).next()[0]);
  return rate_from(*this, z, hot, temperature_factor());
}

void DarkParams::pixel_rates(std::uint64_t seed, std::uint64_t item0, int n, float* rate) const {
  double z[CounterBlocks::kMax] = {};
  CounterBlocks b;
  if (dsnu_e_per_s > 0.0) {
    counter_blocks(seed, Stream::Dsnu, 0, item0, n, b);
    const StandardNormal normal;
    for (std::uint64_t slow = normal.fast_batch(b.w[0], n, z); slow; slow &= slow - 1) {
      const int i = __builtin_ctzll(slow);
      LazyCounterRng more(seed, Stream::Dsnu, 0, item0 + std::uint64_t(i), 1);
      z[i] = normal(b.w[0][i], more);
    }
  }
  const bool any_hot = hot_pixel_fraction > 0.0;
  if (any_hot) counter_blocks(seed, Stream::HotPixel, 0, item0, n, b);
  const double factor = temperature_factor();
  for (int i = 0; i < n; ++i) rate[i] = rate_from(*this, z[i], any_hot && is_hot(*this, b.w[0][i]), factor);
}

}  // namespace starsim::detector
