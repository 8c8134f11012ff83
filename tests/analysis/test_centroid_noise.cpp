// Centroiders on noisy frames: scatter against the Cramer-Rao bound and
// against each estimator's own uncertainty estimate.
//
// Set-up: a bright, well-sampled star (N = 2e4 e-, sigma = 1.0 px) at a fixed
// full-frame position (310.27, 409.62) in a 21 x 21 ROI, background 20 e-/px,
// read noise 5 e-, gain 0.5 DN/e-, offset 10 DN, quantised to whole DN;
// 400 frames with Poisson + normal noise from CounterRng.
//
// Statistics: the standard deviation of 400 samples has a relative standard
// error 1/sqrt(2 * 399) = 3.5%. The Gaussian fit must lie within [0.85, 1.3]
// of the joint bound (4 standard errors below, > 8 above an efficient
// estimator); the reported uncertainties within [0.7, 1.4] of the measured
// scatter (> 8 standard errors either side, leaving room for the first-order
// error propagation).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "starsim/analysis/centroid_cog.h"
#include "starsim/analysis/centroid_gauss_fit.h"
#include "starsim/analysis/centroid_squared_cog.h"
#include "starsim/analysis/centroid_threshold_cog.h"
#include "starsim/analysis/centroid_windowed.h"
#include "starsim/analysis/crb.h"
#include "test_centroid_helpers.h"

using namespace starsim;
using namespace starsim::analysis;
namespace t = starsim::analysis::test;

namespace {

constexpr double kX = 310.27, kY = 409.62, kFluxE = 2e4, kSigma = 1.0;
constexpr double kBgE = 20.0, kReadE = 5.0, kGain = 0.5, kOffset = 10.0;
constexpr int kFrames = 400;
const Window kRoi{300, 400, 21, 21};

struct Stats {
  std::string name;
  double std_x = 0, std_y = 0;     // measured scatter
  double est_x = 0, est_y = 0;     // RMS of the reported 1-sigma
  double mean_x = 0, mean_y = 0;
  double slope_x = 1, slope_y = 1;  // d(noise-free estimate)/d(true position)
  int failed = 0;
};

struct Run {
  CrbResult crb;
  std::vector<Stats> stats;
};

const Run& run() {
  static const Run r = [] {
    NoiseModel noise;
    noise.gain_e_per_dn = 1.0 / kGain;
    noise.offset_dn = kOffset;
    noise.read_noise_dn = kGain * kReadE;
    noise.quantization_dn2 = 1.0 / 12.0;
    const double bg_dn = kOffset + kGain * kBgE;
    const double bg_sigma_dn = kGain * std::sqrt(kBgE + kReadE * kReadE);
    const double M = std::round(bg_dn + 5.0 * bg_sigma_dn);  // 5-sigma threshold

    ThresholdCogParams tp;
    tp.threshold_dn = M;
    tp.noise = noise;
    CogParams cp;
    cp.threshold_dn = M;
    cp.background_dn = bg_dn;
    cp.noise = noise;
    SquaredCogParams sp;
    sp.threshold_dn = M;
    sp.noise = noise;
    WindowedCogParams wp;
    wp.sigma_px = kSigma;
    wp.background_dn = bg_dn;
    wp.noise = noise;
    GaussFitParams gp;
    gp.noise = noise;
    GaussFitParams gr = gp;  // uncertainty scaled by the reduced chi-square instead
    gr.uncertainty = GaussUncertainty::Residuals;
    const std::vector<std::pair<std::string, std::shared_ptr<Centroider>>> cs = {
        {"threshold_cog", std::make_shared<ThresholdCog>(tp)},
        {"cog", std::make_shared<Cog>(cp)},
        {"squared_cog", std::make_shared<SquaredCog>(sp)},
        {"windowed_cog", std::make_shared<WindowedCog>(wp)},
        {"gauss_fit", std::make_shared<GaussFitCentroider>(gp)},
        {"gauss_fit/resid", std::make_shared<GaussFitCentroider>(gr)}};

    const ImageD mu = t::star_model(kRoi, kX, kY, kFluxE, kSigma, kBgE);
    t::TestCamera cam;
    cam.gain_dn_per_e = kGain;
    cam.offset_dn = kOffset;
    cam.read_noise_e = kReadE;
    cam.quantize = true;
    std::vector<std::vector<double>> xs(cs.size()), ys(cs.size()), ex(cs.size()), ey(cs.size());
    std::vector<int> failed(cs.size(), 0);
    for (int f = 0; f < kFrames; ++f) {
      const ImageF img = t::noisy_frame(mu, cam, 20240611, std::uint32_t(f));
      for (std::size_t k = 0; k < cs.size(); ++k) {
        const Centroid c = cs[k].second->compute(img, kRoi);
        if (!c.ok()) {
          ++failed[k];
          continue;
        }
        xs[k].push_back(c.x);
        ys[k].push_back(c.y);
        ex[k].push_back(c.sigma_x * c.sigma_x);
        ey[k].push_back(c.sigma_y * c.sigma_y);
      }
    }
    // Slope of each estimator's noise-free response at the star's position
    // (central difference, +-0.01 px): a biased estimator's bound is
    // |slope| / sqrt(I_xx) (Cramer-Rao bound of a biased estimator:
    // var >= (dE[x^]/dx)^2 / I_xx; the noise-free slope stands in for dE/dx).
    std::vector<double> slope_x(cs.size()), slope_y(cs.size());
    auto expected_dn = [&](double x, double y) {
      ImageD e = t::star_model(kRoi, x, y, kFluxE, kSigma, kBgE);
      for (double& v : e.pixels()) v = kOffset + kGain * v;
      return convert<float>(e);
    };
    constexpr double h = 0.01;
    const ImageF xp = expected_dn(kX + h, kY), xm = expected_dn(kX - h, kY);
    const ImageF yp = expected_dn(kX, kY + h), ym = expected_dn(kX, kY - h);
    for (std::size_t k = 0; k < cs.size(); ++k) {
      slope_x[k] = (cs[k].second->compute(xp, kRoi).x - cs[k].second->compute(xm, kRoi).x) / (2 * h);
      slope_y[k] = (cs[k].second->compute(yp, kRoi).y - cs[k].second->compute(ym, kRoi).y) / (2 * h);
    }
    Run out;
    CrbParams p;
    p.flux_e = kFluxE;
    p.sigma_px = kSigma;
    p.background_e = kBgE;
    // Quantisation (1/12 DN^2) expressed in electrons adds to the read variance.
    p.read_noise_e = std::sqrt(kReadE * kReadE + (1.0 / 12.0) / (kGain * kGain));
    p.x_px = kX;
    p.y_px = kY;
    p.half_width_px = 10;  // the 21 x 21 ROI
    out.crb = cramer_rao_bound(p);
    for (std::size_t k = 0; k < cs.size(); ++k) {
      Stats s;
      s.name = cs[k].first;
      s.failed = failed[k];
      s.slope_x = slope_x[k];
      s.slope_y = slope_y[k];
      if (xs[k].size() > 2) {
        s.std_x = t::std_of(xs[k]);
        s.std_y = t::std_of(ys[k]);
        s.mean_x = t::mean_of(xs[k]);
        s.mean_y = t::mean_of(ys[k]);
        s.est_x = std::sqrt(t::mean_of(ex[k]));
        s.est_y = std::sqrt(t::mean_of(ey[k]));
      }
      out.stats.push_back(s);
    }
    return out;
  }();
  return r;
}

const Stats& stats_of(const std::string& name) {
  for (const auto& s : run().stats)
    if (s.name == name) return s;
  throw std::logic_error("no centroider " + name);
}

}  // namespace

TEST_CASE("noisy frames: every centroider's scatter is reported against the Cramer-Rao bound",
          "[centroid][noise]") {
  const Run& r = run();
  char line[256];
  std::snprintf(line, sizeof line, "CRB (joint / position only): x %.5f / %.5f px, y %.5f / %.5f px",
                r.crb.sigma_x_joint_px, r.crb.sigma_x_px, r.crb.sigma_y_joint_px, r.crb.sigma_y_px);
  WARN(line);
  for (const Stats& s : r.stats) {
    std::snprintf(line, sizeof line,
                  "%-14s std x %.5f y %.5f px = %.2f / %.2f x CRB; estimated %.5f / %.5f; "
                  "mean offset %+.4f / %+.4f px; slope %.3f / %.3f; failed %d",
                  s.name.c_str(), s.std_x, s.std_y, s.std_x / r.crb.sigma_x_joint_px,
                  s.std_y / r.crb.sigma_y_joint_px, s.est_x, s.est_y, s.mean_x - kX, s.mean_y - kY,
                  s.slope_x, s.slope_y, s.failed);
    WARN(line);
    INFO(s.name);
    CHECK(s.failed == 0);
    // No estimator may beat its (bias-corrected) bound by more than the
    // sampling error of a 400-frame standard deviation (4 sigma: 0.85).
    CHECK(s.std_x > 0.85 * std::abs(s.slope_x) * r.crb.sigma_x_px);
    CHECK(s.std_y > 0.85 * std::abs(s.slope_y) * r.crb.sigma_y_px);
  }
}

TEST_CASE("noisy frames: the Gaussian fit's scatter stays within 1.3x the Cramer-Rao bound",
          "[centroid][noise][gauss_fit]") {
  const Run& r = run();
  const Stats& g = stats_of("gauss_fit");
  CHECK(g.std_x / r.crb.sigma_x_joint_px < 1.3);
  CHECK(g.std_y / r.crb.sigma_y_joint_px < 1.3);
  CHECK(g.std_x / r.crb.sigma_x_joint_px > 0.85);
  CHECK(g.std_y / r.crb.sigma_y_joint_px > 0.85);
  // Unbiased: the mean of 400 fits is within 4 standard errors of the truth.
  CHECK(std::abs(g.mean_x - kX) < 4 * g.std_x / std::sqrt(double(kFrames)));
  CHECK(std::abs(g.mean_y - kY) < 4 * g.std_y / std::sqrt(double(kFrames)));
}

TEST_CASE("noisy frames: each centroider's uncertainty estimate matches its scatter within 0.7..1.4",
          "[centroid][noise]") {
  for (const Stats& s : run().stats) {
    INFO(s.name << ": estimated " << s.est_x << " / " << s.est_y << ", measured " << s.std_x
                << " / " << s.std_y);
    CHECK(s.est_x / s.std_x > 0.7);
    CHECK(s.est_x / s.std_x < 1.4);
    CHECK(s.est_y / s.std_y > 0.7);
    CHECK(s.est_y / s.std_y < 1.4);
  }
}
