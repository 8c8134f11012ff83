// Noise-free properties of the centroiders, bad input, and the settings round trip.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "starsim/analysis/centroid.h"
#include "starsim/analysis/centroid_cog.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/analysis/centroid_gauss_fit.h"
#include "starsim/analysis/centroid_squared_cog.h"
#include "starsim/analysis/centroid_threshold_cog.h"
#include "starsim/analysis/centroid_windowed.h"
#include "starsim/core/error.h"
#include "test_centroid_helpers.h"

using namespace starsim;
using namespace starsim::analysis;
using starsim::analysis::test::star_image;

namespace {

constexpr double kPi = 3.14159265358979323846;

NoiseModel unit_noise() {
  NoiseModel n;
  n.gain_e_per_dn = 1.0;
  n.read_noise_dn = 1.0;
  return n;
}

struct Named {
  std::string name;
  std::shared_ptr<Centroider> c;
};

// All estimators, tuned for a star on a background of `bg` DN.
std::vector<Named> all_centroiders(double bg, double threshold, double sigma) {
  ThresholdCogParams t;
  t.threshold_dn = threshold;
  t.noise = unit_noise();
  CogParams c_thr;
  c_thr.threshold_dn = threshold;
  c_thr.noise = unit_noise();
  CogParams c_all;
  c_all.background_dn = bg;
  c_all.noise = unit_noise();
  SquaredCogParams sq;
  sq.threshold_dn = threshold;
  sq.noise = unit_noise();
  WindowedCogParams w;
  w.sigma_px = sigma;
  w.background_dn = bg;
  w.noise = unit_noise();
  WindowedCogParams w_auto = w;
  w_auto.sigma_px = 0.0;
  GaussFitParams g;
  g.noise = unit_noise();
  return {{"threshold_cog", std::make_shared<ThresholdCog>(t)},
          {"cog (raw weights, thresholded)", std::make_shared<Cog>(c_thr)},
          {"cog (background-subtracted, all pixels)", std::make_shared<Cog>(c_all)},
          {"squared_cog", std::make_shared<SquaredCog>(sq)},
          {"windowed_cog", std::make_shared<WindowedCog>(w)},
          {"windowed_cog (automatic width)", std::make_shared<WindowedCog>(w_auto)},
          {"gauss_fit", std::make_shared<GaussFitCentroider>(g)}};
}

}  // namespace

TEST_CASE("every centroider returns a symmetric star's pixel-centre position within 1e-9 px",
          "[centroid]") {
  const Window w{100, 200, 15, 15};
  const double x = 107.0, y = 207.0, bg = 10.0;
  const ImageF img = star_image(w, x, y, 1e4, 1.2, bg);
  for (const auto& [name, c] : all_centroiders(bg, 20.0, 1.2)) {
    INFO(name);
    const Centroid r = c->compute(img, w);
    REQUIRE(r.ok());
    CHECK(std::abs(r.x - x) < 1e-9);
    CHECK(std::abs(r.y - y) < 1e-9);
    CHECK(r.sigma_x > 0.0);
    CHECK(r.sigma_y > 0.0);
    CHECK(r.roi == w);
  }
}

TEST_CASE("centre-of-gravity estimators return a star centred on a pixel corner within 1e-9 px",
          "[centroid]") {
  // Even-sized ROI symmetric about (107.5, 207.5): symmetric for all weights.
  const Window w{100, 200, 16, 16};
  const double x = 107.5, y = 207.5, bg = 10.0;
  const ImageF img = star_image(w, x, y, 1e4, 1.2, bg);
  for (const auto& [name, c] : all_centroiders(bg, 20.0, 1.2)) {
    INFO(name);
    const Centroid r = c->compute(img, w);
    REQUIRE(r.ok());
    CHECK(std::abs(r.x - x) < 1e-9);
    CHECK(std::abs(r.y - y) < 1e-9);
  }
}

TEST_CASE("gauss fit recovers a pixel-integrated Gaussian within 1e-6 px at any sub-pixel phase",
          "[centroid][gauss_fit]") {
  const Window w{40, 60, 17, 17};
  GaussFitParams p;
  p.noise = unit_noise();
  const GaussFitCentroider fit(p);
  for (double sigma : {0.6, 1.0, 1.7}) {
    for (int a = 0; a < 10; ++a) {
      for (double uy : {0.0, 0.37, 0.5, 0.81}) {
        const double x = 48.0 + 0.1 * a, y = 67.0 + uy, flux = 5e4, bg = 12.0;
        const ImageF img = star_image(w, x, y, flux, sigma, bg);
        const GaussFit r = fit.fit(img, w);
        INFO("sigma " << sigma << " x " << x << " y " << y << ": "
                      << describe_centroid_flags(r.centroid.flags));
        REQUIRE(r.centroid.ok());
        CHECK(std::abs(r.centroid.x - x) < 1e-6);
        CHECK(std::abs(r.centroid.y - y) < 1e-6);
        CHECK(r.centroid.flux == Approx(flux).epsilon(1e-6));
        CHECK(r.sigma_x_px == Approx(sigma).epsilon(1e-6));
        CHECK(r.background_dn == Approx(bg).epsilon(1e-5));
      }
    }
  }
}

TEST_CASE("gauss fit in fixed and elliptical width modes recovers the position within 1e-6 px",
          "[centroid][gauss_fit]") {
  const Window w{0, 0, 15, 15};
  const double x = 7.23, y = 6.61, sigma = 1.1;
  const ImageF img = star_image(w, x, y, 2e4, sigma, 5.0);
  GaussFitParams p;
  p.noise = unit_noise();
  p.sigma_mode = GaussSigmaMode::Fixed;
  p.sigma_px = sigma;
  const Centroid fixed = GaussFitCentroider(p).compute(img, w);
  REQUIRE(fixed.ok());
  CHECK(std::abs(fixed.x - x) < 1e-6);
  CHECK(std::abs(fixed.y - y) < 1e-6);
  p.sigma_mode = GaussSigmaMode::Elliptical;
  p.sigma_px = 0.0;
  const GaussFit ell = GaussFitCentroider(p).fit(img, w);
  REQUIRE(ell.centroid.ok());
  CHECK(std::abs(ell.centroid.x - x) < 1e-6);
  CHECK(std::abs(ell.centroid.y - y) < 1e-6);
  CHECK(ell.sigma_x_px == Approx(sigma).epsilon(1e-6));
  CHECK(ell.sigma_y_px == Approx(sigma).epsilon(1e-6));
  p.sigma_mode = GaussSigmaMode::Free;
  p.fit_background = false;
  p.background_dn = 5.0;
  const Centroid nob = GaussFitCentroider(p).compute(img, w);
  REQUIRE(nob.ok());
  CHECK(std::abs(nob.x - x) < 1e-6);
}

TEST_CASE("gauss fit leaves saturated pixels out and still finds the star", "[centroid][gauss_fit]") {
  const Window w{0, 0, 15, 15};
  const double x = 7.3, y = 6.8;
  ImageF img = star_image(w, x, y, 2e5, 1.3, 20.0);
  const float sat = 6000.0f;  // peak ~ 2e5 / (2 pi 1.3^2) ~ 1.9e4 DN: the core saturates
  int nsat = 0;
  for (float& v : img.pixels())
    if (v >= sat) {
      v = sat;
      ++nsat;
    }
  REQUIRE(nsat >= 4);
  GaussFitParams p;
  p.noise = unit_noise();
  p.noise.saturation_dn = sat;
  const Centroid r = GaussFitCentroider(p).compute(img, w);
  REQUIRE(r.ok());
  CHECK((r.flags & kCentroidSaturated) != 0);
  CHECK(r.npix == int(w.pixels()) - nsat);
  CHECK(std::abs(r.x - x) < 1e-5);
  CHECK(std::abs(r.y - y) < 1e-5);
  CHECK(r.flux == Approx(2e5).epsilon(1e-5));
}

TEST_CASE("plain centre of gravity reproduces the analytic S-curve of docs/physics.md section 2.2",
          "[centroid]") {
  // ff = 1, no threshold, no noise, large window:
  // bias(u) = sum_k (-1)^k / (pi k) exp(-2 pi^2 sigma^2 k^2) sin(2 pi k u).
  CogParams p;
  p.noise = unit_noise();
  const Cog cog(p);
  const Window w{0, 0, 21, 21};
  for (double sigma : {0.3, 0.4}) {
    double max_bias = 0.0;
    for (int a = 0; a <= 20; ++a) {
      const double u = -0.5 + 0.05 * a, x = 10.0 + u;
      const ImageF img = star_image(w, x, 10.0, 1e4, sigma);
      double bias = 0.0;
      for (int k = 1; k <= 50; ++k)
        bias += std::pow(-1.0, k) / (kPi * k) * std::exp(-2 * kPi * kPi * sigma * sigma * k * k) *
                std::sin(2 * kPi * k * u);
      const Centroid r = cog.compute(img, w);
      REQUIRE(r.ok());
      INFO("sigma " << sigma << " u " << u);
      CHECK(std::abs((r.x - x) - bias) < 2e-7);  // float pixels: ~1e-7 relative rounding
      max_bias = std::max(max_bias, std::abs(bias));
    }
    // docs/physics.md section 2.2: max |bias| 0.054 px at sigma 0.3, 0.0135 at 0.4.
    CHECK(max_bias == Approx(sigma == 0.3 ? 0.054 : 0.0135).epsilon(0.03));
  }
}

TEST_CASE("windowed centre of gravity is unbiased on a well-sampled star at any phase",
          "[centroid][windowed]") {
  // Gaussian weight x Gaussian star is a Gaussian of width ~1.06 px: its
  // sampling (aliasing) bias is of order exp(-2 pi^2 1.06^2) ~ 1e-9 px.
  WindowedCogParams p;
  p.sigma_px = 1.5;
  p.noise = unit_noise();
  p.control.convergence_px = 1e-10;
  p.control.max_iterations = 100;
  const WindowedCog wc(p);
  const Window w{0, 0, 21, 21};
  for (double u : {0.1, 0.25, 0.4}) {
    const double x = 10.0 + u, y = 10.0 - u / 2;
    const Centroid r = wc.compute(star_image(w, x, y, 1e4, 1.5), w);
    REQUIRE(r.ok());
    CHECK(std::abs(r.x - x) < 1e-6);
    CHECK(std::abs(r.y - y) < 1e-6);
    CHECK(r.iterations < 100);
  }
}

TEST_CASE("thresholded centre of gravity weights pixels by f - M exactly as eq. (1)-(2)",
          "[centroid]") {
  // Three pixels in a row: 10, 30, 60 DN with M = 20 -> weights 0, 10, 40.
  ImageF img(3, 1, 0.0f, 50, 70);
  img(0, 0) = 10.0f;
  img(1, 0) = 30.0f;
  img(2, 0) = 60.0f;
  ThresholdCogParams p;
  p.threshold_dn = 20.0;
  p.noise = unit_noise();
  const Centroid r = ThresholdCog(p).compute(img, img.window());
  REQUIRE(r.ok());
  CHECK(r.x == Approx(50.0 + (1 * 10.0 + 2 * 40.0) / 50.0).epsilon(1e-14));
  CHECK(r.y == Approx(70.0).epsilon(1e-14));
  CHECK(r.flux == Approx(50.0).epsilon(1e-14));
  CHECK(r.npix == 2);
  // Propagated variance: sum var_i (x_i - x)^2 / (sum h)^2 with var = f + 1 + 1/12.
  const double xl = (1 * 10.0 + 2 * 40.0) / 50.0;
  const double v1 = 30 + 1 + 1.0 / 12, v2 = 60 + 1 + 1.0 / 12;
  const double var = (v1 * (1 - xl) * (1 - xl) + v2 * (2 - xl) * (2 - xl)) / (50.0 * 50.0);
  CHECK(r.sigma_x == Approx(std::sqrt(var)).epsilon(1e-12));
  CHECK((r.flags & kCentroidSaturated) == 0);
  p.noise.saturation_dn = 60.0;  // the 60 DN pixel is saturated: flagged, still measured
  const Centroid rsat = ThresholdCog(p).compute(img, img.window());
  CHECK(rsat.ok());
  CHECK((rsat.flags & kCentroidSaturated) != 0);
  CHECK(rsat.x == r.x);
  // Squared weights 100, 1600.
  SquaredCogParams s;
  s.threshold_dn = 20.0;
  s.noise = unit_noise();
  const Centroid rs = SquaredCog(s).compute(img, img.window());
  CHECK(rs.x == Approx(50.0 + (1 * 100.0 + 2 * 1600.0) / 1700.0).epsilon(1e-14));
}

TEST_CASE("bad input gives a not-ok result with a flag saying why", "[centroid][errors]") {
  const Window w{10, 10, 11, 11};
  const double bg = 10.0;
  const ImageF star = star_image(w, 15.0, 15.0, 1e4, 1.0, bg);
  const ImageF flat(w, float(bg));
  for (const auto& [name, c] : all_centroiders(bg, 20.0, 1.0)) {
    INFO(name);
    const Centroid empty = c->compute(star, Window{12, 12, 0, 5});
    CHECK_FALSE(empty.ok());
    CHECK((empty.flags & kCentroidEmptyRoi) != 0);
    const Centroid outside = c->compute(star, Window{100, 100, 5, 5});
    CHECK_FALSE(outside.ok());
    CHECK((outside.flags & kCentroidRoiOutside) != 0);
    CHECK(std::isnan(outside.x));
    const Centroid nothing = c->compute(flat, w);
    CHECK_FALSE(nothing.ok());
    CHECK((nothing.flags & kCentroidNoSignal) != 0);
    CHECK(describe_centroid_flags(nothing.flags).find("no pixel above threshold") != std::string::npos);
    // A ROI hanging over the image edge is clipped, flagged, and still measured.
    const Centroid clipped = c->compute(star, Window{5, 5, 21, 21});
    CHECK(clipped.ok());
    CHECK((clipped.flags & kCentroidRoiClipped) != 0);
    CHECK(clipped.roi == w);
    CHECK(std::abs(clipped.x - 15.0) < 1e-6);
  }
}

TEST_CASE("invalid centroider parameters throw ParamError naming the key", "[centroid][errors]") {
  auto key_of = [](auto&& make) -> std::string {
    try {
      make();
    } catch (const ParamError& e) {
      return e.key();
    }
    return "(no error)";
  };
  CHECK(key_of([] {
          ThresholdCogParams p;
          p.threshold_dn = NAN;
          ThresholdCog c(p);
        }) == "threshold_dn");
  CHECK(key_of([] {
          CogParams p;
          p.noise.gain_e_per_dn = 0.0;
          Cog c(p);
        }) == "gain_e_per_dn");
  CHECK(key_of([] {
          SquaredCogParams p;
          p.noise.read_noise_dn = 0.0;
          p.noise.quantization_dn2 = 0.0;
          SquaredCog c(p);
        }) == "read_noise_dn");
  CHECK(key_of([] {
          WindowedCogParams p;
          p.sigma_px = -1.0;
          WindowedCog c(p);
        }) == "sigma_px");
  CHECK(key_of([] {
          WindowedCogParams p;
          p.control.max_iterations = 0;
          WindowedCog c(p);
        }) == "max_iterations");
  CHECK(key_of([] {
          GaussFitParams p;
          p.sigma_mode = GaussSigmaMode::Fixed;
          GaussFitCentroider c(p);
        }) == "sigma_px");
  CHECK(key_of([] {
          GaussFitParams p;
          p.fit_background = false;
          GaussFitCentroider c(p);
        }) == "background_dn");
  CHECK(key_of([] { parse_gauss_sigma_mode("round"); }) == "sigma_mode");
}

TEST_CASE("centroider settings survive a JSON round trip and rebuild the same estimator",
          "[centroid][factory]") {
  const Window w{0, 0, 13, 13};
  const ImageF img = star_image(w, 6.3, 5.8, 1e4, 1.1, 8.0);
  std::vector<CentroiderParams> all;
  ThresholdCogParams t;
  t.threshold_dn = 20.0;
  t.noise = unit_noise();
  t.noise.saturation_dn = 255.0;
  all.emplace_back(t);
  CogParams c;  // threshold -inf is written as "-inf"
  c.background_dn = 8.0;
  all.emplace_back(c);
  SquaredCogParams s;
  s.threshold_dn = 15.0;
  all.emplace_back(s);
  WindowedCogParams wp;
  wp.sigma_px = 1.1;
  wp.background_dn = 8.0;
  wp.control.max_iterations = 30;
  all.emplace_back(wp);
  GaussFitParams g;  // background NaN is written as null
  g.sigma_mode = GaussSigmaMode::Elliptical;
  g.uncertainty = GaussUncertainty::Residuals;
  g.control.reweight = false;
  all.emplace_back(g);
  for (const auto& p : all) {
    const nlohmann::json j = to_json(p);
    INFO(j.dump());
    const CentroiderParams back = centroider_params_from_json(nlohmann::json::parse(j.dump()));
    CHECK(to_json(back) == j);
    CHECK(method_name(back) == method_name(p));
    const Centroid a = make_centroider(p)->compute(img, w);
    const Centroid b = make_centroider(back)->compute(img, w);
    REQUIRE(a.ok());
    CHECK(a.x == b.x);
    CHECK(a.y == b.y);
    CHECK(a.sigma_x == b.sigma_x);
  }
  auto key_of = [](const nlohmann::json& j) -> std::string {
    try {
      centroider_params_from_json(j);
    } catch (const ParamError& e) {
      return e.key();
    }
    return "(no error)";
  };
  CHECK(key_of({{"method", "threshold_cog"}, {"treshold_dn", 3}}) == "treshold_dn");
  CHECK(key_of({{"method", "barycentre"}}) == "method");
  CHECK(key_of({{"threshold_dn", 3}}) == "method");
  CHECK(key_of({{"method", "cog"}, {"noise", {{"gain_e_per_dn", -1}}}}) == "gain_e_per_dn");
  CHECK(key_of({{"method", "gauss_fit"}, {"control", {{"max_iterations", 2.5}}}}) == "max_iterations");
  CHECK(key_of({{"method", "windowed_cog"}, {"sigma_px", "wide"}}) == "sigma_px");
}

TEST_CASE("square_window is 2 * half_width + 1 wide and centred on the pixel", "[centroid]") {
  CHECK(square_window(10, 20, 3) == Window{7, 17, 7, 7});
  CHECK(square_window(0, 0, 0) == Window{0, 0, 1, 1});
}
