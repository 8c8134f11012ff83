#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "starsim/core/rng.h"

using starsim::CounterRng;
using starsim::Stream;

TEST_CASE("CounterRng draws are a pure function of (seed, stream, frame, item)", "[core]") {
  CounterRng a(42, Stream::Shot, 3, 1234567), b(42, Stream::Shot, 3, 1234567);
  for (int k = 0; k < 10; ++k) CHECK(a.next() == b.next());
  // Each coordinate of the counter changes the output.
  const auto ref = CounterRng(42, Stream::Shot, 3, 1234567).next();
  CHECK(CounterRng(43, Stream::Shot, 3, 1234567).next() != ref);
  CHECK(CounterRng(42, Stream::Read, 3, 1234567).next() != ref);
  CHECK(CounterRng(42, Stream::Shot, 4, 1234567).next() != ref);
  CHECK(CounterRng(42, Stream::Shot, 3, 1234568).next() != ref);
  CHECK(CounterRng(42, Stream::Shot, 3, 1234567ull + (1ull << 32)).next() != ref);
}

TEST_CASE("CounterRng uniforms lie in (0,1) with mean 1/2 and normals have unit variance", "[core]") {
  // n = 2e5: standard error of the mean of U(0,1) is 0.29/sqrt(n) = 6.5e-4; 5 sigma bound.
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    CounterRng r(7, Stream::User, 0, std::uint64_t(i));
    const double u = r.uniform();
    REQUIRE(u > 0.0);
    REQUIRE(u < 1.0);
    su += u;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
  }
  CHECK(std::abs(su / n - 0.5) < 5 * 0.2887 / std::sqrt(double(n)));
  CHECK(std::abs(sn / n) < 5 / std::sqrt(double(n)));
  // var of the sample variance of N(0,1) is 2/n.
  CHECK(std::abs(sn2 / n - 1.0) < 5 * std::sqrt(2.0 / n));
}

TEST_CASE("53-bit uniforms from two words never hit 0 or 1", "[core]") {
  CHECK(CounterRng::to_open01(0u, 0u) > 0.0);
  CHECK(CounterRng::to_open01(0xffffffffu, 0xffffffffu) < 1.0);
  CHECK(CounterRng::to_open01(0u) > 0.0);
  CHECK(CounterRng::to_open01(0xffffffffu) < 1.0);
}
