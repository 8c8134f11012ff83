#pragma once
// Dark signal: dark current with optional temperature doubling, its fixed
// pattern (DSNU, EMVA 1288 section 8) and hot pixels.
//
// | key                      | unit     | default | meaning                                   |
// |--------------------------|----------|---------|-------------------------------------------|
// | dark_current_e_per_s     | e-/s     | 0       | mean dark rate at reference_temperature_K |
// | dsnu_e_per_s             | e-/s     | 0       | rms of the dark rate over pixels          |
// | hot_pixel_fraction       | fraction | 0       | probability that a pixel is hot, [0, 1]   |
// | hot_pixel_rate_e_per_s   | e-/s     | 0       | extra dark rate of a hot pixel            |
// | temperature_K            | K        | unset   | sensor temperature; unset = reference     |
// | reference_temperature_K  | K        | 293.15  | temperature of the rates above            |
// | doubling_K               | K        | 7       | dark current doubles every doubling_K     |
//
// Pixel i's dark rate (e-/s), a fixed pattern identical in every frame:
//   rate_i = 2^((T - T_ref) / doubling_K) * (max(0, dark + dsnu z_i) + hot_i * hot_rate)
// (doubling every 6-8 K: docs/physics.md section 7), z_i ~ N(0, 1) from
// CounterRng(seed, Stream::Dsnu, 0, i), hot_i = [u_i < hot_pixel_fraction]
// with u_i from CounterRng(seed, Stream::HotPixel, 0, i). The clip at 0 only
// matters when dsnu is comparable to dark.
#include <cstdint>
#include <optional>

namespace starsim::detector {

struct DarkParams {
  double dark_current_e_per_s = 0.0;
  double dsnu_e_per_s = 0.0;
  double hot_pixel_fraction = 0.0;
  double hot_pixel_rate_e_per_s = 0.0;
  std::optional<double> temperature_K;
  double reference_temperature_K = 293.15;
  double doubling_K = 7.0;
  void validate() const;  // throws ParamError(key, reason)

  // 2^((T - T_ref) / doubling_K), 1 when temperature_K is unset.
  double temperature_factor() const;
  // True when every pixel has the same rate (no DSNU, no hot pixels).
  bool uniform() const { return dsnu_e_per_s == 0.0 && (hot_pixel_fraction == 0.0 || hot_pixel_rate_e_per_s == 0.0); }
  // The uniform rate temperature_factor() * dark_current_e_per_s.
  double mean_rate_e_per_s() const { return temperature_factor() * dark_current_e_per_s; }

  // rate_i of the formula above (as float, the precision of the pattern maps);
  // z_i from word 0 of the Dsnu item (slow path: its later blocks), u_i
  // from word 0 of the HotPixel item.
  float pixel_rate_e_per_s(std::uint64_t seed, std::uint64_t pixel) const;
  // rate[i] = pixel_rate_e_per_s(seed, item0 + i) for 0 <= i < n <= 64.
  void pixel_rates(std::uint64_t seed, std::uint64_t item0, int n, float* rate) const;
};

}  // namespace starsim::detector
