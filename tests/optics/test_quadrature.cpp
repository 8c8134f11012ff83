#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "optics_test_util.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/psf.h"
#include "starsim/optics/quadrature.h"

using namespace starsim::optics;

TEST_CASE("Gauss-Legendre n-point rules integrate polynomials of degree 2n-1 exactly", "[optics][quadrature]") {
  for (int n = 1; n <= 64; ++n) {
    const GaussLegendreRule& g = gauss_legendre(n);
    REQUIRE(g.nodes.size() == std::size_t(n));
    double wsum = 0, even = 0, odd = 0;
    for (int i = 0; i < n; ++i) {
      wsum += g.weights[i];
      even += g.weights[i] * std::pow(g.nodes[i], 2 * n - 2);  // integral = 2 / (2n - 1)
      odd += g.weights[i] * std::pow(g.nodes[i], 2 * n - 1);   // integral = 0
      if (i > 0) CHECK(g.nodes[i] > g.nodes[i - 1]);
    }
    CHECK(wsum == Approx(2.0).epsilon(1e-14));
    CHECK(even == Approx(2.0 / (2 * n - 1)).epsilon(1e-13));
    CHECK(std::abs(odd) < 1e-14);
  }
  CHECK_THROWS(gauss_legendre(0));
  CHECK_THROWS(gauss_legendre(65));
}

namespace {
// A PSF that relies on the default (quadrature) integrate and integrate_grid.
class QuadratureOnlyGaussian final : public Psf {
 public:
  QuadratureOnlyGaussian(double s, QuadratureParams q) : Psf(q), s_(s) {}
  double density(double dx, double dy) const override {
    return std::exp(-(dx * dx + dy * dy) / (2 * s_ * s_)) / (2 * std::numbers::pi * s_ * s_);
  }
  double radius(double) const override { return 10 * s_; }

 private:
  double s_;
};
}  // namespace

TEST_CASE("Default Psf quadrature converges to the exact pixel integral as the knob grows", "[optics][quadrature]") {
  const double sigma = 0.6, cx = 5.3, cy = 7.8;
  const PixelAperture ap{-0.3, 0.5, -0.5, 0.4};
  GaussianPsf exact(GaussianParams::circular(sigma));
  const auto ref = optics_test::render(exact, cx, cy, 5, ap);
  double prev_err = 1.0;
  for (QuadratureParams q : {QuadratureParams{2, 1}, QuadratureParams{4, 1}, QuadratureParams{8, 2}}) {
    QuadratureOnlyGaussian psf(sigma, q);
    const auto got = optics_test::render(psf, cx, cy, 5, ap);
    double err = 0;
    for (std::size_t i = 0; i < got.v.size(); ++i) err = std::max(err, std::abs(got.v[i] - ref.v[i]));
    CHECK(err < prev_err);
    prev_err = err;
  }
  CHECK(prev_err < 1e-9);  // default knob {8, 2} on a sigma = 0.6 px Gaussian
}

TEST_CASE("QuadratureParams rejects orders and subdivisions outside 1..64 by key", "[optics][quadrature][params]") {
  using optics_test::param_error_key;
  CHECK(param_error_key([] { QuadratureParams{0, 2}.validate(); }) == "order");
  CHECK(param_error_key([] { QuadratureParams{65, 2}.validate(); }) == "order");
  CHECK(param_error_key([] { QuadratureParams{8, 0}.validate(); }) == "subdivisions");
  CHECK(param_error_key([] { QuadratureParams{8, 2}.validate(); }) == "<none>");
}
