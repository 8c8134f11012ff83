// Samplers: Philox batches equal CounterRng; Poisson and normal draws follow
// their distributions (moments and goodness of fit), across the switch from
// inversion to PTRS and on the slow paths.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "detector_test_helpers.h"
#include "starsim/core/rng.h"
#include "starsim/detector/counter_batch.h"
#include "starsim/detector/sampling.h"

using namespace starsim;
using namespace starsim::detector;
using starsim::detector::test::poisson_pmf;

namespace {

// n draws of Poisson(mu), one CounterRng item per draw.
std::vector<double> draw_poisson(double mu, int n, std::uint64_t seed) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const auto b = CounterRng(seed, Stream::User, 0, std::uint64_t(i)).next();
    LazyCounterRng more(seed, Stream::User, 1, std::uint64_t(i));
    v[std::size_t(i)] = poisson(mu, b[0], b[1], more);
  }
  return v;
}

std::vector<double> draw_table(const PoissonTable& t, int n, std::uint64_t seed) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[std::size_t(i)] = t(CounterRng(seed, Stream::User, 2, std::uint64_t(i)).next()[0]);
  return v;
}

// Mean and variance of Poisson(mu) draws within 5 standard errors:
// se(mean) = sqrt(mu/n), se(var) = sqrt((mu + 2 mu^2)/n) (Poisson: mu4 = mu + 3 mu^2).
void check_poisson_moments(const std::vector<double>& v, double mu) {
  const auto m = test::moments(v.begin(), v.end());
  const double n = double(v.size());
  INFO("mu = " << mu << ", mean = " << m.mean << ", var = " << m.var);
  CHECK(std::abs(m.mean - mu) < 5.0 * std::sqrt(mu / n));
  CHECK(std::abs(m.var - mu) < 5.0 * std::sqrt((mu + 2.0 * mu * mu) / n));
  for (double x : v) REQUIRE(x == std::floor(x));  // integers
}

// Pearson chi-square against the pmf, bins with expected count >= 20 (tails
// pooled). Under H0 chi2 ~ dof +- sqrt(2 dof); the bound dof + 6 sqrt(2 dof)
// is exceeded with probability < 1e-6.
void check_poisson_fit(const std::vector<double>& v, double mu) {
  std::map<long, double> count;
  for (double x : v) count[long(x)] += 1;
  const double n = double(v.size());
  const long lo_k = long(std::max(0.0, mu - 12.0 * std::sqrt(mu) - 5)),
             hi_k = long(mu + 12.0 * std::sqrt(mu) + 15);
  double chi2 = 0, pooled_e = 0, pooled_o = 0;
  int bins = 0;
  for (long k = 0; k <= hi_k; ++k) {
    const double e = k < lo_k ? 0.0 : n * poisson_pmf(mu, double(k));
    const double o = count.count(k) ? count[k] : 0.0;
    pooled_e += e;
    pooled_o += o;
    if (pooled_e >= 20.0) {
      chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
      ++bins;
      pooled_e = pooled_o = 0;
    }
  }
  double beyond = 0;
  for (const auto& [k, c] : count)
    if (k > hi_k) beyond += c;
  pooled_o += beyond;
  pooled_e += std::max(0.0, n - [&] {
    double s = 0;
    for (long k = lo_k; k <= hi_k; ++k) s += n * poisson_pmf(mu, double(k));
    return s;
  }());
  if (pooled_e > 0) {
    chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / std::max(pooled_e, 1.0);
    ++bins;
  }
  const double dof = bins - 1;
  INFO("mu = " << mu << ", chi2 = " << chi2 << ", dof = " << dof);
  CHECK(chi2 < dof + 6.0 * std::sqrt(2.0 * dof));
}

}  // namespace

TEST_CASE("counter_blocks equals CounterRng block 0 for every item, including across 2^32",
          "[detector][sampling]") {
  INFO("code path: " << counter_blocks_isa());
  const std::uint64_t starts[] = {0, 12345, (1ull << 32) - 10, (1ull << 32) - 64, 5000000001ull};
  for (std::uint64_t item0 : starts) {
    for (int n : {1, 15, 17, 64}) {
      CounterBlocks b;
      counter_blocks(0x1234567890abcdefull, Stream::Shot, 7, item0, n, b);
      for (int i = 0; i < n; ++i) {
        const auto r = CounterRng(0x1234567890abcdefull, Stream::Shot, 7, item0 + std::uint64_t(i)).next();
        for (int j = 0; j < 4; ++j) REQUIRE(b.w[j][i] == r[j]);
      }
    }
  }
}

TEST_CASE("Poisson sampler has mean and variance mu on both sides of the inversion/PTRS switch",
          "[detector][sampling]") {
  const int n = 200000;
  for (double mu : {0.05, 0.7, 3.0, 9.99, 10.0, 10.01, 37.5, 1000.0, 1.0e5}) {
    check_poisson_moments(draw_poisson(mu, n, 11), mu);
  }
  // Zero, negative and NaN means give 0.
  LazyCounterRng more(1, Stream::User, 0, 0);
  CHECK(poisson(0.0, 123u, 456u, more) == 0.0);
  CHECK(poisson(-3.0, 123u, 456u, more) == 0.0);
  CHECK(poisson(std::nan(""), 123u, 456u, more) == 0.0);
}

TEST_CASE("Poisson sampler matches the Poisson pmf (chi-square) for small and large means",
          "[detector][sampling]") {
  const int n = 200000;
  for (double mu : {0.3, 4.0, 9.99, 10.0, 23.0, 400.0}) {
    check_poisson_fit(draw_poisson(mu, n, 21), mu);
  }
}

TEST_CASE("PoissonTable draws match the Poisson pmf for means from 0.5 to 1e6",
          "[detector][sampling]") {
  const int n = 200000;
  for (double mu : {0.5, 6.0, 9.99, 51.0, 1.0e4, 1.0e6}) {
    const PoissonTable t(mu);
    const auto v = draw_table(t, n, 31);
    check_poisson_moments(v, mu);
    check_poisson_fit(v, mu);
  }
  CHECK_THROWS_AS(PoissonTable(0.0), std::invalid_argument);
  CHECK_THROWS_AS(PoissonTable(2.0e6), std::invalid_argument);
}

TEST_CASE("PoissonTable batch equals single draws and stays inside its support",
          "[detector][sampling]") {
  for (double mu : {0.5, 51.0, 1.0e4}) {
    const PoissonTable t(mu);
    CounterBlocks b;
    double out[CounterBlocks::kMax];
    for (std::uint64_t item0 = 0; item0 < 64 * 200; item0 += 64) {
      for (int n : {64, 13}) {
        counter_blocks(3, Stream::User, 0, item0, n, b);
        t.batch(b.w[0], n, out);
        for (int i = 0; i < n; ++i) {
          REQUIRE(out[i] == t(b.w[0][i]));
          REQUIRE(out[i] >= std::max(0.0, std::floor(mu - 9.0 * std::sqrt(mu))));
          REQUIRE(out[i] <= std::ceil(mu + 10.0 * std::sqrt(mu) + 10.0));
        }
      }
    }
    for (std::uint32_t w : {0u, 1u, 0x7FFFFFFFu, 0xFFFFFFFFu}) CHECK(t(w) >= 0.0);
  }
}

TEST_CASE("exp_basic is within 2 ulp of exp on the Poisson inversion range", "[detector][sampling]") {
  double worst = 0;
  for (int i = 0; i <= 200000; ++i) {
    const double x = -12.0 + 24.0 * i / 200000.0;
    const double e = std::exp(x);
    worst = std::max(worst, std::abs(detail::exp_basic(x) - e) / e);
  }
  CHECK(worst < 4.5e-16);  // 2 ulp = 2 * 2^-52 relative at worst
}

TEST_CASE("add_poisson_small (batched inversion) equals the one-by-one sampler", "[detector][sampling]") {
  CounterBlocks b;
  double mean[CounterBlocks::kMax], out[CounterBlocks::kMax];
  for (std::uint64_t item0 = 0; item0 < 64 * 500; item0 += 64) {
    counter_blocks(8, Stream::User, 0, item0, 64, b);
    for (int n : {64, 41, 7}) {
      for (int i = 0; i < n; ++i) {
        // Means over (-1, 13): negative, zero, inversion and PTRS lanes mixed.
        mean[i] = -1.0 + 14.0 * CounterRng::to_open01(b.w[3][i]);
        if (i % 9 == 0) mean[i] = 0.0;
        out[i] = 100.0;
      }
      const std::uint64_t big = add_poisson_small(mean, b.w[0], n, out);
      for (int i = 0; i < n; ++i) {
        LazyCounterRng more(8, Stream::User, 1, item0 + std::uint64_t(i));
        if (mean[i] >= kPoissonPtrsMin) {
          REQUIRE((big >> i & 1) == 1);
          REQUIRE(out[i] == 100.0);
        } else {
          REQUIRE((big >> i & 1) == 0);
          REQUIRE(out[i] == 100.0 + poisson(mean[i], b.w[0][i], b.w[1][i], more));
        }
      }
    }
  }
}

TEST_CASE("log_factorial equals lgamma(k + 1) to 1e-13 relative", "[detector][sampling]") {
  for (double k : {0.0, 1.0, 2.0, 5.0, 15.0, 16.0, 17.0, 30.0, 100.0, 1.0e4, 1.0e9})
    CHECK(std::abs(log_factorial(k) - std::lgamma(k + 1.0)) <= 1e-13 * std::max(1.0, std::lgamma(k + 1.0)));
}

TEST_CASE("Ziggurat tables close: the top layer has the same area as the base strip",
          "[detector][sampling]") {
  const auto& t = ziggurat_tables();
  constexpr int n = ZigguratTables::kLayers;
  const double r = ZigguratTables::kR;
  // v = r f(r) + integral_r^inf f (base strip) and x_{n-1} (1 - f(x_{n-1})) = v (top layer).
  CHECK(std::abs(t.v - (r * std::exp(-0.5 * r * r) + std::sqrt(M_PI / 2) * std::erfc(r / std::sqrt(2.0)))) < 1e-16);
  // With kR the top layer closes to 4e-12 relative (rounding through the 1023
  // steps of x_i = f^-1(v / x_{i-1} + f(x_{i-1}))); an r off by 1e-10
  // relative already misses by 2e-6, so 1e-10 pins kR.
  const double top = t.x[n - 1] * (1.0 - std::exp(-0.5 * t.x[n - 1] * t.x[n - 1]));
  INFO("top layer area " << top << " vs v " << t.v);
  CHECK(std::abs(top - t.v) < 1e-10 * t.v);
  for (int i = 1; i < n; ++i) REQUIRE(t.x[i] < t.x[i - 1]);
}

TEST_CASE("StandardNormal batch fast path equals single draws", "[detector][sampling]") {
  const StandardNormal normal;
  CounterBlocks b;
  double z[CounterBlocks::kMax];
  int slow_count = 0;
  for (std::uint64_t item0 = 0; item0 < 64 * 2000; item0 += 64) {
    counter_blocks(4, Stream::Read, 1, item0, 61, b);
    const std::uint64_t slow = normal.fast_batch(b.w[3], 61, z);
    for (int i = 0; i < 61; ++i) {
      LazyCounterRng more(4, Stream::User, 0, item0 + std::uint64_t(i));
      if (slow >> i & 1) ++slow_count;
      else REQUIRE(z[i] == normal(b.w[3][i], more));
    }
  }
  // 0.43 % of 122000 draws take the slow path: 524 +- 23.
  CHECK(std::abs(slow_count - 0.00428 * 122000) < 5 * 23);
}

TEST_CASE("StandardNormal has the moments and CDF of N(0,1), tail included",
          "[detector][sampling]") {
  const int n = 2000000;
  const StandardNormal normal;
  std::vector<double> z(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const auto b = CounterRng(5, Stream::User, 0, std::uint64_t(i)).next();
    LazyCounterRng more(5, Stream::User, 1, std::uint64_t(i));
    z[std::size_t(i)] = normal(b[3], more);
  }
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0, tail = 0;
  for (double x : z) {
    s1 += x;
    s2 += x * x;
    s3 += x * x * x;
    s4 += x * x * x * x;
    tail += std::abs(x) > ZigguratTables::kR;
  }
  const double dn = n;
  // Standard errors of the sample moments of N(0,1): sqrt(1/n), sqrt(2/n),
  // sqrt(15/n), sqrt(96/n); 5 sigma bounds.
  CHECK(std::abs(s1 / dn) < 5 * std::sqrt(1 / dn));
  CHECK(std::abs(s2 / dn - 1) < 5 * std::sqrt(2 / dn));
  CHECK(std::abs(s3 / dn) < 5 * std::sqrt(15 / dn));
  CHECK(std::abs(s4 / dn - 3) < 5 * std::sqrt(96 / dn));
  // Tail beyond r (drawn by the slow path): expected n erfc(r/sqrt2) = 107.5, Poisson 5 sigma.
  const double e_tail = dn * std::erfc(ZigguratTables::kR / std::sqrt(2.0));
  CHECK(std::abs(tail - e_tail) < 5 * std::sqrt(e_tail));
  // Kolmogorov-Smirnov distance; P(D > 1.95 / sqrt(n)) < 0.001.
  std::sort(z.begin(), z.end());
  double d = 0;
  for (int i = 0; i < n; ++i) {
    const double F = 0.5 * std::erfc(-z[std::size_t(i)] / std::sqrt(2.0));
    d = std::max({d, std::abs(F - double(i) / dn), std::abs(F - double(i + 1) / dn)});
  }
  CHECK(d < 1.95 / std::sqrt(dn));
}
