#pragma once
// Counter-based random numbers (Philox4x32-10, Salmon et al. SC'11, via
// Random123). A draw is a pure function of (seed, stream, frame, pixel, k):
// no state is shared between pixels, so results never depend on evaluation
// order, thread count or tiling.
//   seed   : user seed (64 bit) -> the Philox key
//   stream : which physical process (Stream below), so processes are independent
//   frame  : frame index (fixed patterns use frame = 0 with their own stream)
//   pixel  : full-frame pixel index y * width + x (64 bit), or any other item id
//   k      : the k-th block of 4 words for this item (rejection samplers use k > 0)
#include <Random123/philox.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>

namespace starsim {

enum class Stream : std::uint32_t {
  Shot = 1,        // Poisson photo/dark/background electrons
  Read = 2,        // read noise
  Prnu = 3,        // fixed pattern: gain non-uniformity
  Dsnu = 4,        // fixed pattern: dark signal non-uniformity
  HotPixel = 5,    // fixed pattern: hot pixels
  Turntable = 6,   // micro-step turntable position error
  Scene = 7,       // random star fields
  User = 100,      // first free id for experiments
};

class CounterRng {
 public:
  CounterRng(std::uint64_t seed, Stream stream, std::uint32_t frame, std::uint64_t item)
      : key_{{std::uint32_t(seed), std::uint32_t(seed >> 32)}},
        ctr_{{std::uint32_t(item), std::uint32_t(item >> 32), frame,
              std::uint32_t(stream) << 20}} {}

  // Next block of four 32-bit words. Up to 2^20 blocks per item.
  std::array<std::uint32_t, 4> next() {
    r123::Philox4x32 g;
    const auto r = g(ctr_, key_);
    ++ctr_[3];
    return {r[0], r[1], r[2], r[3]};
  }
  // Uniform on the open interval (0, 1) from a 32-bit word.
  static double to_open01(std::uint32_t w) { return (double(w) + 0.5) * 0x1p-32; }
  // Uniform on (0, 1) with 52-bit resolution from two words ((m + 1/2) 2^-52
  // with m < 2^52 is exactly representable, so the result is never 0 or 1).
  static double to_open01(std::uint32_t hi, std::uint32_t lo) {
    const std::uint64_t m = ((std::uint64_t(hi) << 32) | lo) >> 12;
    return (double(m) + 0.5) * 0x1p-52;
  }
  double uniform() {
    if (have_ == 0) { buf_ = next(); have_ = 4; }
    return to_open01(buf_[4 - have_--]);
  }
  // Standard normal (Box-Muller, Box & Muller 1958), one value per call.
  double normal() {
    const double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  r123::Philox4x32::key_type key_;
  r123::Philox4x32::ctr_type ctr_;
  std::array<std::uint32_t, 4> buf_{};
  int have_ = 0;
};

// 64-bit mix (splitmix64 finaliser, Steele et al. 2014) for deriving sub-seeds.
inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Seed of a labelled sub-run: mix64 of the base seed and the FNV-1a 64 hash of
// `label` (e.g. a sweep point's "key=value;..." text), in 0 .. 2^63 - 1 (the
// range of scene.seed). Depends only on (base, label), never on an index, so
// adding points to a study leaves the other points' seeds unchanged.
inline std::uint64_t derive_seed(std::uint64_t base, std::string_view label) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a 64 offset basis
  for (unsigned char c : label) h = (h ^ c) * 0x100000001b3ULL;
  return mix64(mix64(base) ^ h) >> 1;
}

}  // namespace starsim
