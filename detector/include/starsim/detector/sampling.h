#pragma once
// Samplers for the detector chain, fed with explicit 32-bit words; exact up
// to the resolution of those words (probabilities 2^-32 for inversion and the
// alias table, values 2^-21 of a ziggurat layer for the normal).
//
// | sampler          | words of the caller's block | rare extra draws           |
// |------------------|-----------------------------|----------------------------|
// | StandardNormal   | w (layer + value)           | more.uniform(), 0.43 %     |
// | poisson, mu<10   | w0 (inversion)              | none                       |
// | poisson, mu>=10  | w0, w1 (first PTRS trial)   | more.uniform(), 2 per retry |
// | PoissonTable     | w (alias method)            | none                       |
//
// No physics parameters; the numerical constants are those of the cited
// algorithms. `More` is any type with `double uniform()` returning a uniform
// on (0, 1) (CounterRng, LazyCounterRng); it is touched only on the rare slow
// paths (ziggurat wedge/tail, 0.43 %; PTRS beyond its first trial), so one
// Philox block per pixel suffices almost always.
//
// Which sampler draws a value must depend only on that value's own inputs
// (never on neighbouring pixels), so that windows equal the full frame.
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "starsim/core/rng.h"

namespace starsim::detector {

// ---------------------------------------------------------------------------
// Extra uniforms for the rare paths: CounterRng(seed, stream, frame, item),
// skipping its first `skip` blocks, constructed only when first used.
class LazyCounterRng {
 public:
  LazyCounterRng(std::uint64_t seed, Stream stream, std::uint32_t frame, std::uint64_t item,
                 int skip = 0)
      : seed_(seed), item_(item), frame_(frame), stream_(stream), skip_(skip) {}
  double uniform() {
    if (!rng_) {
      rng_.emplace(seed_, stream_, frame_, item_);
      for (int k = 0; k < skip_; ++k) rng_->next();
    }
    return rng_->uniform();
  }

 private:
  std::uint64_t seed_, item_;
  std::uint32_t frame_;
  Stream stream_;
  int skip_;
  std::optional<CounterRng> rng_;
};

// ---------------------------------------------------------------------------
// Standard normal by the ziggurat method (Marsaglia & Tsang 2000, J. Stat.
// Softw. 5(8)) with 1024 layers, in Doornik's (2005) form where the layer
// index and the value come from independent bits (of one 32-bit word). With
// 1024 layers 99.57 % of draws take the fast path (256 layers: 98.5 %).
struct ZigguratTables {
  static constexpr int kLayers = 1024;
  // Start of the tail for 1024 layers: the root r of "the top layer closes"
  // (v / x_1023 + f(x_1023) = 1 with v = r f(r) + integral_r^inf f), found by
  // bisection; the same solver gives Marsaglia & Tsang's 3.6541528853610088
  // for 256 layers. Checked by the test suite.
  static constexpr double kR = 4.038849846109505;
  double v = 0.0;                       // area of each layer, f(x) = exp(-x^2/2)
  std::array<double, kLayers + 1> x{};  // layer right edges: x[0] = v/f(r), x[1] = r, x[1024] = 0
  std::array<double, kLayers> ratio{};   // x[i+1]/x[i]: fast-accept bound of layer i
  std::array<double, kLayers + 1> f{};  // f(x[i]); layer i spans heights [f[i], f[i+1]]
};
const ZigguratTables& ziggurat_tables();

namespace detail {
template <class More>
double normal_slow(const ZigguratTables& t, int i, double u, More& more) {
  constexpr double r = ZigguratTables::kR;
  for (;;) {
    if (i == 0) {
      // Tail beyond r (Marsaglia 1964, Technometrics 6, 101).
      double x, y;
      do {
        x = std::log(more.uniform()) / r;
        y = std::log(more.uniform());
      } while (-2.0 * y < x * x);
      return u < 0.0 ? x - r : r - x;
    }
    // Wedge of layer i: accept if a uniform height in [f_i, f_i+1] lies under f(x).
    const double x = u * t.x[i];
    if (t.f[i] + more.uniform() * (t.f[i + 1] - t.f[i]) < std::exp(-0.5 * x * x)) return x;
    i = int(more.uniform() * ZigguratTables::kLayers);  // floor: uniform < 1
    u = 2.0 * more.uniform() - 1.0;
    if (std::abs(u) < t.ratio[i]) return u * t.x[i];
  }
}
}  // namespace detail

class StandardNormal {
 public:
  StandardNormal() : t_(ziggurat_tables()) {}
  // One word: bits 0-9 choose the layer, bits 10-31 give a 22-bit signed
  // uniform u in (-1, 1) (resolution 2^-21); the sign of u is the sign of the result.
  template <class More>
  double operator()(std::uint32_t w, More& more) const {
    const int i = int(w & 0x3FFu);
    const double u = (double(w >> 10) + 0.5) * 0x1p-21 - 1.0;  // exact, never 0 or +-1
    if (std::abs(u) < t_.ratio[i]) return u * t_.x[i];        // 99.57 % of draws
    return detail::normal_slow(t_, i, u, more);
  }

  // The fast path for n <= 64 words at once (AVX-512 when available):
  // z[i] = operator()(w[i], .) wherever bit i of the returned mask is 0;
  // where it is 1 the caller must call operator() (the slow path).
  std::uint64_t fast_batch(const std::uint32_t* w, int n, double* z) const;

 private:
  const ZigguratTables& t_;
};

// ---------------------------------------------------------------------------
// Poisson. Inversion (sequential search of the CDF, Devroye 1986 X.3.3) for
// mu < kPoissonPtrsMin, the PTRS transformed rejection of Hörmann (1993,
// Insurance: Math. Econ. 12, 39) for mu >= kPoissonPtrsMin, where it is valid.
// Inversion compares a uniform of 32-bit resolution with the CDF.
inline constexpr double kPoissonPtrsMin = 10.0;
// Means above this return round(mu): Poisson's relative spread 1/sqrt(mu) is
// then below 3e-8 and the value far beyond any full well.
inline constexpr double kPoissonExactMax = 0x1p50;

// ln(k!) for k >= 0 (exact table below 16, Stirling series above).
double log_factorial(double k);

namespace detail {
inline constexpr int kInvTerms = 64;  // CDF terms searched for mu < 10 (P(X > 40) < 1e-12)

// exp(x) for -700 < x < 700 from +, -, * only (Cody & Waite 1980 reduction
// x = k ln2 + r, |r| <= ln2/2, then Taylor to r^13: truncation < 5e-18), so
// the scalar and the AVX-512 batch code give the same bits. Within 2 ulp.
// (Out of line, like inversion(), so that every caller shares the library's
// build, which forbids FMA contraction.)
double exp_basic(double x);

struct PtrsConstants {  // Hörmann (1993), algorithm PTRS, step 0
  double mu, slam, loglam, b, a, inv_alpha, vr;
  explicit PtrsConstants(double m)
      : mu(m), slam(std::sqrt(m)), loglam(std::log(m)), b(0.931 + 2.53 * slam),
        a(-0.059 + 0.02483 * b), inv_alpha(1.1239 + 1.1328 / (b - 3.4)),
        vr(0.9277 - 3.6224 / (b - 2.0)) {}
};

// One PTRS trial with U in (-0.5, 0.5), V in (0, 1); returns k >= 0 on acceptance, -1 on rejection.
inline double ptrs_trial(const PtrsConstants& c, double U, double V) {
  const double us = 0.5 - std::abs(U);
  const double y = (2.0 * c.a / us + c.b) * U + c.mu + 0.43;
  if (y < 0.0) return -1.0;                  // k = floor(y) < 0
  const double k = double(std::int64_t(y));  // floor for y >= 0
  if (us >= 0.07 && V <= c.vr) return k;     // quick acceptance
  if (us < 0.013 && V > us) return -1.0;
  if (std::log(V) + std::log(c.inv_alpha) - std::log(c.a / (us * us) + c.b) <=
      -c.mu + k * c.loglam - log_factorial(k))
    return k;
  return -1.0;
}

// Smallest k with u < F(k) (u = CounterRng::to_open01(w)), F summed from
// p_0 = exp_basic(-mean) by p_k = p_{k-1} mean (1/k), k <= kInvTerms - 1.
double inversion(double mean, std::uint32_t w);

}  // namespace detail

// Poisson(mean) from two words: inversion of w0 for mean < 10; for mean >= 10
// PTRS with the first trial's (U, V) from (w0, w1) and further trials from more.
template <class More>
double poisson(double mean, std::uint32_t w0, std::uint32_t w1, More& more) {
  if (!(mean > 0.0)) return 0.0;
  if (mean < kPoissonPtrsMin) return detail::inversion(mean, w0);
  if (mean >= kPoissonExactMax) return std::floor(mean + 0.5);
  const detail::PtrsConstants c(mean);
  double k = detail::ptrs_trial(c, CounterRng::to_open01(w0) - 0.5, CounterRng::to_open01(w1));
  while (k < 0.0) {
    const double U = more.uniform() - 0.5;
    k = detail::ptrs_trial(c, U, more.uniform());
  }
  return k;
}

// Batched inversion: for every i with 0 < mean[i] < kPoissonPtrsMin adds
// poisson(mean[i], w[i], ., .) to out[i] (AVX-512 when available). Returns the
// mask of lanes with mean[i] >= kPoissonPtrsMin (or NaN), left to the caller;
// lanes with mean[i] <= 0 are untouched. n <= 64.
std::uint64_t add_poisson_small(const double* mean, const std::uint32_t* w, int n, double* out);

// Poisson of one fixed mean (0 < mean <= kPoissonTableMax) by Walker's alias
// method (Walker 1977, ACM TOMS 3, 253; table set-up of Vose 1991, IEEE TSE
// 17, 972) over k in [mean - 9 sqrt(mean), mean + 10 sqrt(mean) + 10] (the
// mass left out is below 1e-18). Column j = top bits of the word, the low
// bits decide between j and its alias: one table read per draw, probabilities
// resolved to 2^-32 like the inversion. Built once for the flat part of a
// frame (background + dark floor); 128 B to 256 kB.
inline constexpr double kPoissonTableMax = 0x1p20;

class PoissonTable {
 public:
  explicit PoissonTable(double mean);
  double mean() const { return mean_; }
  double operator()(std::uint32_t w) const {
    const std::uint32_t j = w >> shift_;
    const std::uint64_t e = table_[j];
    const std::uint32_t k = (w & low_mask_) < std::uint32_t(e) ? j : std::uint32_t(e >> 32);
    return double(k_lo_ + k);
  }
  // out[i] = operator()(w[i]) for n words (AVX-512 when available).
  void batch(const std::uint32_t* w, int n, double* out) const;

 private:
  double mean_;
  std::uint32_t k_lo_ = 0;
  int shift_ = 24;                 // 32 - log2(columns)
  std::uint32_t low_mask_ = 0;     // 2^shift - 1
  std::vector<std::uint64_t> table_;  // per column: threshold (low 32 bits) | alias << 32
};

}  // namespace starsim::detector
