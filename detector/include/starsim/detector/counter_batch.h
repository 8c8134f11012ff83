#pragma once
// First blocks of CounterRng for a run of consecutive items, computed many at
// a time (16 lanes with AVX-512F, 8 with AVX2, chosen at run time; scalar
// Random123 otherwise). Bit-identical to CounterRng(seed, stream, frame,
// item0 + i).next() for every i and every instruction set: Philox is integer
// arithmetic, so the choice of code path never changes an image.
#include <cstdint>

#include "starsim/core/rng.h"

namespace starsim::detector {

struct CounterBlocks {
  static constexpr int kMax = 64;  // items per call
  // w[j][i] = word j of block 0 of item item0 + i (word-planar for SIMD stores).
  alignas(64) std::uint32_t w[4][kMax];
};

// Fills out.w[.][0..n) for items item0 .. item0 + n - 1; 0 < n <= CounterBlocks::kMax.
void counter_blocks(std::uint64_t seed, Stream stream, std::uint32_t frame, std::uint64_t item0,
                    int n, CounterBlocks& out);

// Name of the code path in use ("avx512f", "avx2" or "scalar"), for reports.
const char* counter_blocks_isa();

}  // namespace starsim::detector
