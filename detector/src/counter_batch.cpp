// Philox4x32-10 (Salmon et al., SC'11) on many counters at once. The counter
// and key layout is CounterRng's: ctr = {item lo, item hi, frame, stream << 20},
// key = {seed lo, seed hi}; the test suite checks equality with CounterRng.
#include "starsim/detector/counter_batch.h"

#include <immintrin.h>

namespace starsim::detector {
namespace {

constexpr std::uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;  // Philox multipliers
constexpr std::uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;  // Weyl key increments

struct Setup {
  std::uint32_t k0, k1, lo0, hi, c2, c3;
};

using BatchFn = void (*)(const Setup&, int, CounterBlocks&);

void blocks_scalar(const Setup& s, int n, CounterBlocks& out) {
  const r123::Philox4x32::key_type key = {{s.k0, s.k1}};
  r123::Philox4x32 g;
  for (int i = 0; i < n; ++i) {
    const r123::Philox4x32::ctr_type c = {{s.lo0 + std::uint32_t(i), s.hi, s.c2, s.c3}};
    const auto r = g(c, key);
    for (int j = 0; j < 4; ++j) out.w[j][i] = r[j];
  }
}

// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsic headers
// (_mm512_undefined_epi32); the warning is spurious.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

__attribute__((target("avx512f"))) void blocks_avx512(const Setup& s, int n, CounterBlocks& out) {
  const __m512i m0 = _mm512_set1_epi32(int(kM0)), m1 = _mm512_set1_epi32(int(kM1));
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (int i = 0; i < n; i += 16) {
    __m512i x0 = _mm512_add_epi32(_mm512_set1_epi32(int(s.lo0 + std::uint32_t(i))), lane);
    __m512i x1 = _mm512_set1_epi32(int(s.hi)), x2 = _mm512_set1_epi32(int(s.c2)),
            x3 = _mm512_set1_epi32(int(s.c3));
    std::uint32_t ka = s.k0, kb = s.k1;
    for (int r = 0; r < 10; ++r) {
      const __m512i e0 = _mm512_mul_epu32(x0, m0), o0 = _mm512_mul_epu32(_mm512_srli_epi64(x0, 32), m0);
      const __m512i e1 = _mm512_mul_epu32(x2, m1), o1 = _mm512_mul_epu32(_mm512_srli_epi64(x2, 32), m1);
      const __m512i lo0 = _mm512_mask_blend_epi32(0xAAAA, e0, _mm512_slli_epi64(o0, 32));
      const __m512i hi0 = _mm512_mask_blend_epi32(0xAAAA, _mm512_srli_epi64(e0, 32), o0);
      const __m512i lo1 = _mm512_mask_blend_epi32(0xAAAA, e1, _mm512_slli_epi64(o1, 32));
      const __m512i hi1 = _mm512_mask_blend_epi32(0xAAAA, _mm512_srli_epi64(e1, 32), o1);
      x0 = _mm512_xor_si512(_mm512_xor_si512(hi1, x1), _mm512_set1_epi32(int(ka)));
      x2 = _mm512_xor_si512(_mm512_xor_si512(hi0, x3), _mm512_set1_epi32(int(kb)));
      x1 = lo1;
      x3 = lo0;
      ka += kW0;
      kb += kW1;
    }
    _mm512_store_si512(out.w[0] + i, x0);
    _mm512_store_si512(out.w[1] + i, x1);
    _mm512_store_si512(out.w[2] + i, x2);
    _mm512_store_si512(out.w[3] + i, x3);
  }
}

#pragma GCC diagnostic pop

__attribute__((target("avx2"))) void blocks_avx2(const Setup& s, int n, CounterBlocks& out) {
  const __m256i m0 = _mm256_set1_epi32(int(kM0)), m1 = _mm256_set1_epi32(int(kM1));
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int i = 0; i < n; i += 8) {
    __m256i x0 = _mm256_add_epi32(_mm256_set1_epi32(int(s.lo0 + std::uint32_t(i))), lane);
    __m256i x1 = _mm256_set1_epi32(int(s.hi)), x2 = _mm256_set1_epi32(int(s.c2)),
            x3 = _mm256_set1_epi32(int(s.c3));
    std::uint32_t ka = s.k0, kb = s.k1;
    for (int r = 0; r < 10; ++r) {
      const __m256i e0 = _mm256_mul_epu32(x0, m0), o0 = _mm256_mul_epu32(_mm256_srli_epi64(x0, 32), m0);
      const __m256i e1 = _mm256_mul_epu32(x2, m1), o1 = _mm256_mul_epu32(_mm256_srli_epi64(x2, 32), m1);
      const __m256i lo0 = _mm256_blend_epi32(e0, _mm256_slli_epi64(o0, 32), 0xAA);
      const __m256i hi0 = _mm256_blend_epi32(_mm256_srli_epi64(e0, 32), o0, 0xAA);
      const __m256i lo1 = _mm256_blend_epi32(e1, _mm256_slli_epi64(o1, 32), 0xAA);
      const __m256i hi1 = _mm256_blend_epi32(_mm256_srli_epi64(e1, 32), o1, 0xAA);
      x0 = _mm256_xor_si256(_mm256_xor_si256(hi1, x1), _mm256_set1_epi32(int(ka)));
      x2 = _mm256_xor_si256(_mm256_xor_si256(hi0, x3), _mm256_set1_epi32(int(kb)));
      x1 = lo1;
      x3 = lo0;
      ka += kW0;
      kb += kW1;
    }
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.w[0] + i), x0);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.w[1] + i), x1);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.w[2] + i), x2);
    _mm256_store_si256(reinterpret_cast<__m256i*>(out.w[3] + i), x3);
  }
}

struct Dispatch {
  BatchFn fn;
  const char* name;
};

const Dispatch& dispatch() {
  static const Dispatch d = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return Dispatch{blocks_avx512, "avx512f"};
    if (__builtin_cpu_supports("avx2")) return Dispatch{blocks_avx2, "avx2"};
    return Dispatch{blocks_scalar, "scalar"};
  }();
  return d;
}

}  // namespace

void counter_blocks(std::uint64_t seed, Stream stream, std::uint32_t frame, std::uint64_t item0,
                    int n, CounterBlocks& out) {
  const Setup s{std::uint32_t(seed), std::uint32_t(seed >> 32), std::uint32_t(item0),
                std::uint32_t(item0 >> 32), frame, std::uint32_t(stream) << 20};
  // The SIMD paths add the lane number to the low word only; a run that
  // crosses a multiple of 2^32 items (frames beyond 65536 x 65536) goes scalar.
  if (std::uint32_t(item0) > 0xFFFFFFFFu - std::uint32_t(CounterBlocks::kMax)) {
    for (int i = 0; i < n; ++i) {
      const auto r = CounterRng(seed, stream, frame, item0 + std::uint64_t(i)).next();
      for (int j = 0; j < 4; ++j) out.w[j][i] = r[j];
    }
    return;
  }
  dispatch().fn(s, n, out);
}

const char* counter_blocks_isa() { return dispatch().name; }

}  // namespace starsim::detector
