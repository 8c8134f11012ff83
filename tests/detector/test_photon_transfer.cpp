// Photon transfer (EMVA 1288 release 4, section 6): on pairs of flat frames
// the temporal variance of the DN signal grows linearly with its mean, with
// slope K = 1/gain_e_per_dn, and the dark variance is K^2 (read^2 + dark
// electrons) + 1/12 DN^2 of quantisation noise.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "detector_test_helpers.h"
#include "starsim/detector/detector.h"

using namespace starsim;
using namespace starsim::detector;

namespace {

constexpr int kSide = 256;  // N = 65536 pixels per frame

DetectorParams ptc_params() {
  DetectorParams p;
  p.sensor.width_px = kSide;
  p.sensor.height_px = kSide;
  p.response.prnu_rms = 0.01;        // fixed patterns cancel in the difference frame
  p.dark.dark_current_e_per_s = 20;  // 20 e- of dark signal in 1 s
  p.dark.dsnu_e_per_s = 2;
  p.noise.read_noise_e = 3;
  p.adc.gain_e_per_dn = 2;  // K = 0.5 DN/e-
  p.adc.bias_dn = 50;
  p.adc.adc_bits = 16;
  return p;
}

struct PtcPoint {
  double mean_dn, var_dn;
};

// EMVA 1288 eq. (34)-(35): mean of the two frames, variance from their difference / 2.
PtcPoint ptc_point(const Detector& det, double expected_e, std::uint32_t frame) {
  const ImageD flat(kSide, kSide, expected_e);
  const ImageF a = det.expose(flat, 1.0, 1288, frame), b = det.expose(flat, 1.0, 1288, frame + 1);
  std::vector<double> diff(a.size());
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff[i] = double(a.data()[i]) - double(b.data()[i]);
    sum += 0.5 * (double(a.data()[i]) + double(b.data()[i]));
  }
  const auto d = test::moments(diff.begin(), diff.end());
  return {sum / double(a.size()), 0.5 * d.var};
}

const std::vector<double> kLevels = {100, 400, 1000, 2500, 5000, 10000};  // expected e-

}  // namespace

TEST_CASE("Photon transfer: variance vs mean has slope K = 1/gain within 2% (EMVA 1288)",
          "[detector][ptc]") {
  const Detector det(ptc_params());
  const double K = 1.0 / det.params().adc.gain_e_per_dn;
  const PtcPoint dark = ptc_point(det, 0.0, 0);
  std::vector<double> dm, dv, mu_e;
  std::uint32_t frame = 2;
  for (double e : kLevels) {
    const PtcPoint p = ptc_point(det, e, frame);
    frame += 2;
    dm.push_back(p.mean_dn - dark.mean_dn);
    dv.push_back(p.var_dn - dark.var_dn);
    mu_e.push_back(e);
  }
  double slope, intercept;
  test::fit_line(dm, dv, slope, intercept);
  // Each variance comes from N = 65536 differences: relative standard error
  // sqrt(2/N) = 0.55 %, so the fitted slope is good to ~0.3 %; 2 % is > 6 sigma.
  INFO("fitted K = " << slope << " DN/e-, set K = " << K);
  CHECK(std::abs(slope / K - 1.0) < 0.02);
  // Responsivity: mean DN - dark DN = K * mu_e (PRNU averages to 1 over N
  // pixels: 0.01/256 = 4e-5), within 0.1 %.
  double r_slope, r_icpt;
  test::fit_line(mu_e, dm, r_slope, r_icpt);
  CHECK(std::abs(r_slope / K - 1.0) < 1e-3);
}

TEST_CASE("Photon transfer: dark variance is K^2 (read^2 + dark e-) + 1/12 DN^2", "[detector][ptc]") {
  const Detector det(ptc_params());
  const auto& p = det.params();
  const double K = 1.0 / p.adc.gain_e_per_dn;
  const PtcPoint dark = ptc_point(det, 0.0, 100);
  const double dark_e = p.dark.dark_current_e_per_s * 1.0;  // DSNU has mean 0 (clip at 0 is 10 sigma away)
  const double expected = K * K * (p.noise.read_noise_e * p.noise.read_noise_e + dark_e) + 1.0 / 12.0;
  // Relative standard error of the variance sqrt(2/N) = 0.55 %; 3 % is 5 sigma.
  INFO("dark variance " << dark.var_dn << " DN^2, expected " << expected);
  CHECK(std::abs(dark.var_dn / expected - 1.0) < 0.03);
  CHECK(std::abs(dark.mean_dn - (p.adc.bias_dn + K * dark_e)) < 0.05);
}

TEST_CASE("Photon transfer: without shot noise the variance does not depend on the signal",
          "[detector][ptc]") {
  DetectorParams p = ptc_params();
  p.noise.shot_noise = false;
  p.dark.dark_current_e_per_s = 0;
  p.dark.dsnu_e_per_s = 0;
  const Detector det(p);
  const double K = 1.0 / p.adc.gain_e_per_dn;
  const PtcPoint dark = ptc_point(det, 0.0, 0);
  std::vector<double> dm, dv;
  std::uint32_t frame = 2;
  for (double e : kLevels) {
    const PtcPoint q = ptc_point(det, e + 0.25, frame);  // off the DN grid
    frame += 2;
    dm.push_back(q.mean_dn - dark.mean_dn);
    dv.push_back(q.var_dn);
    // Only read and quantisation noise: K^2 read^2 + 1/12 within 3 % (5 sigma).
    CHECK(std::abs(q.var_dn / (K * K * 9.0 + 1.0 / 12.0) - 1.0) < 0.03);
  }
  double slope, intercept;
  test::fit_line(dm, dv, slope, intercept);
  // Variance errors of 0.013 DN^2 over a 5000 DN lever arm: slope ~ 3e-6;
  // with shot noise the slope would be K = 0.5.
  CHECK(std::abs(slope) < 1e-3 * K);
}
