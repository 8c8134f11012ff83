#include "starsim/detector/sampling.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace starsim::detector {

namespace detail {

double exp_basic(double x) {
  constexpr double kInvLn2 = 1.4426950408889634074, kShift = 0x1.8p52;
  constexpr double kLn2Hi = 6.93147180369123816490e-01, kLn2Lo = 1.90821492927058770002e-10;  // fdlibm
  const double kf = (x * kInvLn2 + kShift) - kShift;  // round to nearest integer
  const double r = (x - kf * kLn2Hi) - kf * kLn2Lo;
  double p = 1.0 / 6227020800.0;  // 1/13!
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  const std::uint64_t bits = std::uint64_t(std::int64_t(kf) + 1023) << 52;  // 2^k
  double scale;
  static_assert(sizeof(scale) == sizeof(bits));
  __builtin_memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}

double inversion(double mean, std::uint32_t w) {
  const double u = CounterRng::to_open01(w);
  double p = exp_basic(-mean), F = p;
  int k = 0;
  while (k < kInvTerms - 1 && F <= u) {  // smallest k with u < F_k
    ++k;
    p *= mean * (1.0 / k);  // p_k = p_{k-1} mean / k (reciprocal: the batch code shares 1/k)
    F += p;
  }
  return k;
}

}  // namespace detail

const ZigguratTables& ziggurat_tables() {
  static const ZigguratTables t = [] {
    // Doornik (2005), ZigNorInit: each layer i >= 1 is the rectangle
    // [0, x_i] x [f(x_i), f(x_{i+1})] of area v; layer 0 is the base strip of
    // width x_0 = v / f(r) (rectangle up to r plus the tail).
    ZigguratTables z;
    constexpr double r = ZigguratTables::kR;
    constexpr int n = ZigguratTables::kLayers;
    const double fr = std::exp(-0.5 * r * r);
    z.v = r * fr + 1.2533141373155002512 * std::erfc(r * 0.70710678118654752440);  // sqrt(pi/2) erfc(r/sqrt2)
    z.x[0] = z.v / fr;
    z.x[1] = r;
    z.x[n] = 0.0;
    double f = fr;
    for (int i = 2; i < n; ++i) {
      z.x[i] = std::sqrt(-2.0 * std::log(z.v / z.x[i - 1] + f));
      f = std::exp(-0.5 * z.x[i] * z.x[i]);
    }
    for (int i = 0; i < n; ++i) z.ratio[i] = z.x[i + 1] / z.x[i];
    for (int i = 0; i <= n; ++i) z.f[i] = std::exp(-0.5 * z.x[i] * z.x[i]);
    return z;
  }();
  return t;
}

double log_factorial(double k) {
  static const auto table = [] {
    std::array<double, 16> t{};
    for (int i = 1; i < 16; ++i) t[i] = t[i - 1] + std::log(double(i));
    return t;
  }();
  if (k < 16.0) return table[std::size_t(k)];
  // Stirling series for ln Gamma(x), x = k + 1 >= 17 (Abramowitz & Stegun 6.1.41);
  // the first omitted term, 1/(1188 x^9), is below 1e-14.
  const double x = k + 1.0, x2 = 1.0 / (x * x);
  return (x - 0.5) * std::log(x) - x + 0.91893853320467274178 +
         (1.0 / 12.0 - x2 * (1.0 / 360.0 - x2 * (1.0 / 1260.0 - x2 / 1680.0))) / x;
}

PoissonTable::PoissonTable(double mean) : mean_(mean) {
  if (!(mean > 0.0 && mean <= kPoissonTableMax))
    throw std::invalid_argument("PoissonTable: mean must be in (0, 2^20]");
  const double sd = std::sqrt(mean);
  const double lo = std::max(0.0, std::floor(mean - 9.0 * sd));  // lower tail < 1e-18
  const double hi = std::ceil(mean + 10.0 * sd + 10.0);         // upper tail < 1e-18
  k_lo_ = std::uint32_t(lo);
  const std::size_t n = std::size_t(hi - lo) + 1;
  // pmf relative to k_lo by q_k = q_{k-1} mean / k (at most e^41), normalised by its sum.
  std::vector<double> p(n);
  double q = 1.0, sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) q *= mean / double(k_lo_ + i);
    p[i] = q;
    sum += q;
  }
  int bits = 4;
  while ((std::size_t(1) << bits) < n) ++bits;
  const std::size_t cols = std::size_t(1) << bits;
  shift_ = 32 - bits;
  low_mask_ = std::uint32_t((std::uint64_t(1) << shift_) - 1);
  // Vose: columns of mass 1 (in units of 1/cols), each holding at most two values.
  std::vector<double> mass(cols, 0.0);
  for (std::size_t i = 0; i < n; ++i) mass[i] = p[i] / sum * double(cols);
  std::vector<std::uint32_t> alias(cols), small, large;
  std::vector<double> keep(cols, 1.0);
  for (std::size_t j = 0; j < cols; ++j) {
    alias[j] = std::uint32_t(j);
    (mass[j] < 1.0 ? small : large).push_back(std::uint32_t(j));
  }
  while (!small.empty() && !large.empty()) {
    const std::uint32_t s = small.back(), l = large.back();
    small.pop_back();
    keep[s] = mass[s];
    alias[s] = l;
    mass[l] -= 1.0 - mass[s];
    if (mass[l] < 1.0) {
      large.pop_back();
      small.push_back(l);
    }
  }
  table_.resize(cols);
  const double scale = double(std::uint64_t(1) << shift_);
  for (std::size_t j = 0; j < cols; ++j) {
    // Keep j when the low bits are below keep * 2^shift (rounded: error <= 2^-33 per column).
    // (2^shift <= 2^28 fits the low 32 bits.)
    const auto thr = std::uint64_t(std::min(scale, std::floor(keep[j] * scale + 0.5)));
    table_[j] = thr | (std::uint64_t(alias[j]) << 32);
  }
}

// ---------------------------------------------------------------------------
// Batched fast paths. The AVX-512 versions evaluate exactly the scalar
// expressions (same operations in the same order, no FMA: the module is built
// with -ffp-contract=off), so they return the same bits.
namespace {

bool has_avx512() {
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
  }();
  return yes;
}

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12 AVX-512 headers, spurious

__attribute__((target("avx512f,avx512dq"))) std::uint64_t normal_fast_avx512(const ZigguratTables& t,
                                                                            const std::uint32_t* w, int n,
                                                                            double* z) {
  std::uint64_t slow = 0;
  const __m512d half = _mm512_set1_pd(0.5), scale = _mm512_set1_pd(0x1p-21), one = _mm512_set1_pd(1.0);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256i vw = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + i));
    const __m256i layer = _mm256_and_si256(vw, _mm256_set1_epi32(0x3FF));
    const __m512d m = _mm512_cvtepu32_pd(_mm256_srli_epi32(vw, 10));
    const __m512d u = _mm512_sub_pd(_mm512_mul_pd(_mm512_add_pd(m, half), scale), one);
    const __m512d ratio = _mm512_i32gather_pd(layer, t.ratio.data(), 8);
    const __m512d x = _mm512_i32gather_pd(layer, t.x.data(), 8);
    const __mmask8 fast = _mm512_cmp_pd_mask(_mm512_abs_pd(u), ratio, _CMP_LT_OQ);
    _mm512_storeu_pd(z + i, _mm512_mul_pd(u, x));
    slow |= std::uint64_t(std::uint8_t(~fast)) << i;
  }
  for (; i < n; ++i) {
    const int layer = int(w[i] & 0x3FFu);
    const double u = (double(w[i] >> 10) + 0.5) * 0x1p-21 - 1.0;
    z[i] = u * t.x[layer];
    if (!(std::abs(u) < t.ratio[layer])) slow |= std::uint64_t(1) << i;
  }
  return slow;
}

__attribute__((target("avx512f,avx512dq"))) void alias_avx512(const std::uint64_t* table, int shift,
                                                               std::uint32_t low_mask, std::uint32_t k_lo,
                                                               const std::uint32_t* w, int n, double* out) {
  const __m128i sh = _mm_cvtsi32_si128(shift);
  const __m512i lo32 = _mm512_set1_epi64(0xFFFFFFFF), lo = _mm512_set1_epi64(k_lo),
                low = _mm512_set1_epi64(low_mask);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256i vw = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + i));
    const __m512i w64 = _mm512_cvtepu32_epi64(vw);
    const __m512i j = _mm512_srl_epi64(w64, sh);
    const __m512i e = _mm512_i64gather_epi64(j, reinterpret_cast<const long long*>(table), 8);
    const __mmask8 keep = _mm512_cmplt_epu64_mask(_mm512_and_si512(w64, low), _mm512_and_si512(e, lo32));
    const __m512i k = _mm512_mask_blend_epi64(keep, _mm512_srli_epi64(e, 32), j);
    _mm512_storeu_pd(out + i, _mm512_cvtepi64_pd(_mm512_add_epi64(k, lo)));
  }
  for (; i < n; ++i) {
    const std::uint32_t jj = w[i] >> shift;
    const std::uint64_t e = table[jj];
    out[i] = double(k_lo + ((w[i] & low_mask) < std::uint32_t(e) ? jj : std::uint32_t(e >> 32)));
  }
}

__attribute__((target("avx512f,avx512dq"))) __m512d exp_basic_avx512(__m512d x) {
  // detail::exp_basic, lane by lane the same operations.
  const __m512d shift = _mm512_set1_pd(0x1.8p52);
  const __m512d kf = _mm512_sub_pd(_mm512_add_pd(_mm512_mul_pd(x, _mm512_set1_pd(1.4426950408889634074)), shift), shift);
  const __m512d r = _mm512_sub_pd(_mm512_sub_pd(x, _mm512_mul_pd(kf, _mm512_set1_pd(6.93147180369123816490e-01))),
                                  _mm512_mul_pd(kf, _mm512_set1_pd(1.90821492927058770002e-10)));
  static constexpr double c[14] = {1.0 / 6227020800.0, 1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0,
                                   1.0 / 362880.0,     1.0 / 40320.0,     1.0 / 5040.0,      1.0 / 720.0,
                                   1.0 / 120.0,        1.0 / 24.0,        1.0 / 6.0,         0.5,
                                   1.0,                1.0};
  __m512d p = _mm512_set1_pd(c[0]);
  for (int i = 1; i < 14; ++i) p = _mm512_add_pd(_mm512_mul_pd(p, r), _mm512_set1_pd(c[i]));
  const __m512i bits = _mm512_slli_epi64(_mm512_add_epi64(_mm512_cvttpd_epi64(kf), _mm512_set1_epi64(1023)), 52);
  return _mm512_mul_pd(p, _mm512_castsi512_pd(bits));
}

// B blocks of 8 lanes at once, interleaved so that the dependent chains of
// the exp and of the CDF search overlap. Returns the mask of large means.
template <int B>
__attribute__((target("avx512f,avx512dq"))) std::uint64_t small_blocks_avx512(const double* mean,
                                                                            const std::uint32_t* w,
                                                                            double* out) {
  const __m512d zero = _mm512_setzero_pd(), ptrs = _mm512_set1_pd(kPoissonPtrsMin), one = _mm512_set1_pd(1.0);
  const __m512d half = _mm512_set1_pd(0.5), scale = _mm512_set1_pd(0x1p-32);
  __m512d mu[B], u[B], p[B], F[B], k[B];
  __mmask8 small[B], go[B];
  std::uint64_t big = 0;
  __mmask8 any = 0;
  for (int b = 0; b < B; ++b) {
    mu[b] = _mm512_loadu_pd(mean + 8 * b);
    const __mmask8 pos = _mm512_cmp_pd_mask(mu[b], zero, _CMP_GT_OQ);
    small[b] = _mm512_mask_cmp_pd_mask(pos, mu[b], ptrs, _CMP_LT_OQ);
    big |= std::uint64_t(__mmask8(pos & ~small[b]) | _mm512_cmp_pd_mask(mu[b], mu[b], _CMP_UNORD_Q)) << (8 * b);
    any |= small[b];
  }
  if (!any) return big;
  for (int b = 0; b < B; ++b) {
    u[b] = _mm512_mul_pd(
        _mm512_add_pd(_mm512_cvtepu32_pd(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + 8 * b))), half), scale);
    p[b] = exp_basic_avx512(_mm512_sub_pd(zero, _mm512_maskz_mov_pd(small[b], mu[b])));
    F[b] = p[b];
    k[b] = zero;
    go[b] = _mm512_mask_cmp_pd_mask(small[b], F[b], u[b], _CMP_LE_OQ);
  }
  // detail::inversion lane by lane: while (k < 63 && F <= u) { ++k; p *= mean * (1/k); F += p; }
  // Lanes still searching all have k = it.
  for (int it = 1; it < detail::kInvTerms; ++it) {
    __mmask8 live = 0;
    for (int b = 0; b < B; ++b) live |= go[b];
    if (!live) break;
    const __m512d ik = _mm512_set1_pd(1.0 / it);
    for (int b = 0; b < B; ++b) {
      k[b] = _mm512_mask_add_pd(k[b], go[b], k[b], one);
      p[b] = _mm512_mask_mul_pd(p[b], go[b], p[b], _mm512_mul_pd(mu[b], ik));
      F[b] = _mm512_mask_add_pd(F[b], go[b], F[b], p[b]);
      go[b] = _mm512_mask_cmp_pd_mask(go[b], F[b], u[b], _CMP_LE_OQ);
    }
  }
  for (int b = 0; b < B; ++b) {
    const __m512d o = _mm512_loadu_pd(out + 8 * b);
    _mm512_storeu_pd(out + 8 * b, _mm512_mask_add_pd(o, small[b], o, k[b]));
  }
  return big;
}

__attribute__((target("avx512f,avx512dq"))) std::uint64_t add_poisson_small_avx512(
    const double* mean, const std::uint32_t* w, int n, double* out) {
  std::uint64_t big = 0;
  int i = 0;
  for (; i + 32 <= n; i += 32) big |= small_blocks_avx512<4>(mean + i, w + i, out + i) << i;
  for (; i + 8 <= n; i += 8) big |= small_blocks_avx512<1>(mean + i, w + i, out + i) << i;
  for (; i < n; ++i) {
    if (mean[i] > 0.0 && mean[i] < kPoissonPtrsMin) out[i] += detail::inversion(mean[i], w[i]);
    else if (!(mean[i] <= 0.0)) big |= std::uint64_t(1) << i;
  }
  return big;
}

#pragma GCC diagnostic pop

}  // namespace

std::uint64_t add_poisson_small(const double* mean, const std::uint32_t* w, int n, double* out) {
  if (has_avx512()) return add_poisson_small_avx512(mean, w, n, out);
  std::uint64_t big = 0;
  for (int i = 0; i < n; ++i) {
    if (mean[i] > 0.0 && mean[i] < kPoissonPtrsMin) out[i] += detail::inversion(mean[i], w[i]);
    else if (!(mean[i] <= 0.0)) big |= std::uint64_t(1) << i;
  }
  return big;
}

std::uint64_t StandardNormal::fast_batch(const std::uint32_t* w, int n, double* z) const {
  if (has_avx512()) return normal_fast_avx512(t_, w, n, z);
  std::uint64_t slow = 0;
  for (int i = 0; i < n; ++i) {
    const int layer = int(w[i] & 0x3FFu);
    const double u = (double(w[i] >> 10) + 0.5) * 0x1p-21 - 1.0;
    z[i] = u * t_.x[layer];
    if (!(std::abs(u) < t_.ratio[layer])) slow |= std::uint64_t(1) << i;
  }
  return slow;
}

void PoissonTable::batch(const std::uint32_t* w, int n, double* out) const {
  if (has_avx512()) return alias_avx512(table_.data(), shift_, low_mask_, k_lo_, w, n, out);
  for (int i = 0; i < n; ++i) out[i] = (*this)(w[i]);
}

}  // namespace starsim::detector
