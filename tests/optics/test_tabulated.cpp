#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <vector>

#include "optics_test_util.h"
#include "starsim/optics/gaussian.h"
#include "starsim/optics/tabulated.h"

using namespace starsim::optics;
using optics_test::render;
using starsim::ImageD;

namespace {

// An asymmetric, off-centre blob on a 41 x 33 table (arbitrary units).
ImageD lopsided_table() {
  ImageD t(41, 33);
  for (int j = 0; j < t.height(); ++j)
    for (int i = 0; i < t.width(); ++i) {
      const double x = i - 23.4, y = j - 14.1;
      t(i, j) = 1000.0 * (std::exp(-(x * x / 30 + y * y / 12)) + 0.3 * std::exp(-((x - 6) * (x - 6) + y * y) / 8));
    }
  return t;
}

// Exact integral of g over a rectangle for a function that is bilinear between the
// table's sample lines: split at those lines, 2-point Gauss-Legendre per cell.
template <class G>
double integrate_piecewise_bilinear(G&& g, const TabulatedPsf& psf, double x0, double x1, double y0, double y1) {
  const double s = psf.params().sample_px;
  auto lines = [&](double a, double b, double c) {
    std::vector<double> v{a, b};
    for (double k = std::ceil(a / s + c); (k - c) * s < b; k += 1) v.push_back((k - c) * s);
    std::sort(v.begin(), v.end());
    return v;
  };
  const auto xs = lines(x0, x1, psf.centroid_index_x()), ys = lines(y0, y1, psf.centroid_index_y());
  double total = 0;
  for (std::size_t b = 0; b + 1 < ys.size(); ++b)
    for (std::size_t a = 0; a + 1 < xs.size(); ++a)
      if (xs[a + 1] > xs[a] && ys[b + 1] > ys[b])
        total += optics_test::integrate_2d(g, xs[a], xs[a + 1], ys[b], ys[b + 1], 2, 1);
  return total;
}

}  // namespace

TEST_CASE("Tabulated PSF is normalised to unit flux", "[optics][tabulated]") {
  TabulatedPsf psf(lopsided_table(), {0.25});
  const double half = 0.25 * 42;
  CHECK(psf.integrate({-half, half, -half, half}) == Approx(1.0).epsilon(1e-13));
  CHECK(render(psf, 20.3, 17.8, 12).sum() == Approx(1.0).epsilon(1e-13));
  // Independent: the bilinear density integrated cell by cell.
  const double flux = integrate_piecewise_bilinear([&](double x, double y) { return psf.density(x, y); }, psf, -half,
                                                   half, -half, half);
  CHECK(flux == Approx(1.0).epsilon(1e-13));
}

TEST_CASE("Tabulated PSF has its light centroid at the origin", "[optics][tabulated]") {
  TabulatedPsf psf(lopsided_table(), {0.25});
  CHECK(psf.centroid_index_x() > 23.4);  // the side lobe pulls the centroid to +x
  const double half = 0.25 * 42;
  const double mx = integrate_piecewise_bilinear([&](double x, double y) { return x * psf.density(x, y); }, psf,
                                                 -half, half, -half, half);
  const double my = integrate_piecewise_bilinear([&](double x, double y) { return y * psf.density(x, y); }, psf,
                                                 -half, half, -half, half);
  CHECK(std::abs(mx) < 1e-12);
  CHECK(std::abs(my) < 1e-12);
}

TEST_CASE("Tabulated PSF pixel integrals are exact for the bilinear interpolant", "[optics][tabulated]") {
  TabulatedPsf psf(lopsided_table(), {0.3});
  const PixelAperture ap{-0.2, 0.5, -0.45, 0.45};
  const double cx = 10.37, cy = 5.62;
  const auto g = render(psf, cx, cy, 7, ap);
  for (int y = g.y0; y < g.y0 + g.h; y += 2)
    for (int x = g.x0; x < g.x0 + g.w; x += 2) {
      const Rect r = pixel_rect(x, y, cx, cy, ap);
      const double ref =
          integrate_piecewise_bilinear([&](double u, double v) { return psf.density(u, v); }, psf, r.x0, r.x1, r.y0, r.y1);
      CHECK(g.at(x, y) == Approx(ref).epsilon(1e-12).margin(1e-16));
      CHECK(g.at(x, y) == Approx(psf.integrate(r)).epsilon(1e-14).margin(1e-18));
    }
}

TEST_CASE("A finely sampled Gaussian table reproduces the Gaussian PSF's pixels", "[optics][tabulated]") {
  const double s = 0.1, sigma = 1.0;
  ImageD t(121, 121);
  for (int j = 0; j < 121; ++j)
    for (int i = 0; i < 121; ++i) {
      const double x = (i - 57.3) * s, y = (j - 61.8) * s;  // off-centre in the table
      t(i, j) = std::exp(-(x * x + y * y) / (2 * sigma * sigma));
    }
  TabulatedPsf tab(t, {s});
  GaussianPsf g(GaussianParams::circular(sigma));
  const double cx = 30.21, cy = 40.66;
  const auto a = render(tab, cx, cy, 5), b = render(g, cx, cy, 5);
  // Bilinear interpolation error, averaged over a sample cell: (s^2 / 12) Laplacian(f) + O(s^4);
  // for the Gaussian, Laplacian(g) = g (r^2 / sigma^4 - 2 / sigma^2).
  double worst = 0, worst_corrected = 0;
  for (int y = b.y0; y < b.y0 + b.h; ++y)
    for (int x = b.x0; x < b.x0 + b.w; ++x) {
      const Rect r = pixel_rect(x, y, cx, cy, {});
      const double lap = optics_test::integrate_2d(
          [&](double u, double v) {
            const double r2 = u * u + v * v;
            return g.density(u, v) * (r2 / std::pow(sigma, 4) - 2 / (sigma * sigma));
          },
          r.x0, r.x1, r.y0, r.y1, 12, 2);
      const double d = a.at(x, y) - b.at(x, y);
      worst = std::max(worst, std::abs(d));
      worst_corrected = std::max(worst_corrected, std::abs(d - s * s / 12 * lap));
    }
  CHECK(worst < 3e-4);             // ~2e-4 at the peak pixel
  CHECK(worst_corrected < 5e-6);   // the remainder is O(s^4)
}

TEST_CASE("Tabulated PSF radius(eps) bounds the flux outside its square", "[optics][tabulated]") {
  TabulatedPsf psf(lopsided_table(), {0.25});
  for (double eps : {1e-2, 1e-4, 1e-8}) {
    const double R = psf.radius(eps);
    CHECK(1.0 - psf.integrate({-R, R, -R, R}) <= eps + 1e-15);
  }
  CHECK(psf.radius(0.0) <= 0.25 * 42);
}

TEST_CASE("Tabulated PSF rejects bad tables and sampling by key", "[optics][tabulated][params]") {
  using optics_test::param_error_key;
  ImageD neg = lopsided_table();
  neg(3, 4) = -1.0;
  CHECK(param_error_key([&] { TabulatedPsf(neg, {0.25}); }) == "table");
  CHECK(param_error_key([] { TabulatedPsf(ImageD(5, 5, 0.0), {0.25}); }) == "table");
  CHECK(param_error_key([] { TabulatedPsf(ImageD(), {0.25}); }) == "table");
  CHECK(param_error_key([] { TabulatedPsf(ImageD(5, 5, 1.0), {0.0}); }) == "sample_px");
}
