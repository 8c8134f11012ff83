// Compensation models on synthetic micro-step runs built from analytic
// S-curves (test_compensation_synth.h): the seed's polynomial (Hu 2017
// Eq. 10-11), the sine method (Wei 2013), Fourier series, integration of the
// step-domain fit into a position correction, and our 2-D (UX, UY) model.
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "test_compensation_synth.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace starsim::analysis;
using namespace starsim::analysis::test;
using starsim::ParamError;

namespace {

SeriesFitParams series(const char* method, int order_or_k = 0) {
  SeriesFitParams p;
  p.method = method;
  if (p.method == "polynomial" && order_or_k > 0) p.order = order_or_k;
  if (p.method == "fourier" && order_or_k > 0) p.harmonics = order_or_k;
  return p;
}

// Thresholded centre of gravity (Hu 2017 Eq. 1-2, weights f - M) of a
// pixel-integrated Gaussian star of width sigma (px) and total flux (DN),
// pixel values clipped at `sat` DN (Eq. 3), in a 9x9 window. Noise-free.
double Phi(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
Point2 thresholded_cog(double xs, double ys, double sigma, double flux, double sat, double M) {
  const long cx = std::lround(xs), cy = std::lround(ys);
  double sx = 0.0, sy = 0.0, sh = 0.0;
  for (long j = cy - 4; j <= cy + 4; ++j) {
    const double fy = Phi((double(j) + 0.5 - ys) / sigma) - Phi((double(j) - 0.5 - ys) / sigma);
    for (long i = cx - 4; i <= cx + 4; ++i) {
      const double fx =
          Phi((double(i) + 0.5 - xs) / sigma) - Phi((double(i) - 0.5 - xs) / sigma);
      const double f = std::min(flux * fx * fy, sat);
      const double h = f >= M ? f - M : 0.0;
      sx += h * double(i);
      sy += h * double(j);
      sh += h;
    }
  }
  return {sx / sh, sy / sh};
}

// An x micro-step run of that star at true y = 500 + v; `across` is the
// measured y centroid.
AxisSeries thresholded_run(double s0, double v) {
  const double sigma = 0.45, flux = 800.0, sat = 255.0, M = 60.0;  // peak ~430 DN: saturated
  AxisRun r;
  for (int i = 0; i < kPositions; ++i) {
    const double s = s0 + i * kStep;
    const Point2 c = thresholded_cog(s, 500.0 + v, sigma, flux, sat, M);
    r.position.push_back(c.x);
    r.truth.push_back(s);
    r.across.push_back(c.y);
  }
  return analyse(r);
}

}  // namespace

TEST_CASE("analyse computes dx, DX, UX and errors exactly as Eq. 6-8", "[compensation]") {
  AxisRun r;
  r.position = {10.9, 11.0, 11.2, 11.25, -0.25};
  r.truth = {10.8, 11.05, 11.2, 11.3, -0.2};
  const AxisSeries s = analyse(r);
  REQUIRE(s.steps() == 4);
  const double dx[] = {11.0 - 10.9, 11.2 - 11.0, 11.25 - 11.2, -0.25 - 11.25};
  const double mean = (dx[0] + dx[1] + dx[2] + dx[3]) / 4.0;
  for (int i = 0; i < 4; ++i) {
    CHECK(s.dx[i] == dx[i]);
    CHECK(s.DX[i] == Approx(dx[i] - mean).margin(1e-15));
  }
  CHECK(s.mean_dx == Approx(mean).margin(1e-15));
  CHECK(s.ux[0] == Approx(0.9).margin(1e-12));
  CHECK(s.ux[1] == Approx(0.0).margin(1e-12));
  CHECK(s.ux[2] == Approx(0.2).margin(1e-12));
  CHECK(s.ux[4] == Approx(0.75).margin(1e-15));  // floor(-0.25) = -1
  CHECK(s.step_ux().size() == 4);                // UX_i of the step's start (x_i)
  CHECK(s.error[0] == Approx(0.1).margin(1e-12));
  CHECK(s.error[4] == Approx(-0.05).margin(1e-12));
  CHECK(subpixel(-1e-18) == 0.0);  // x - floor(x) would round to 1.0
}

TEST_CASE("a 45 degree trajectory decomposes into x and y runs with each other as across",
          "[compensation]") {
  std::vector<Point2> c, t;
  for (int i = 0; i < 10; ++i) {
    const double s = 0.0316 * i / std::sqrt(2.0);
    t.push_back({100.0 + s, 200.0 + s});
    c.push_back({100.0 + s + 0.01 * std::sin(6.283 * s), 200.0 + s - 0.02});
  }
  const auto [rx, ry] = decompose_trajectory(c, t);
  REQUIRE(rx.axis == Axis::X);
  REQUIRE(ry.axis == Axis::Y);
  for (int i = 0; i < 10; ++i) {
    CHECK(rx.position[i] == c[i].x);
    CHECK(rx.across[i] == c[i].y);
    CHECK(ry.position[i] == c[i].y);
    CHECK(ry.across[i] == c[i].x);
    CHECK(ry.truth[i] == t[i].y);
  }
  const AxisSeries sy = analyse(ry);
  CHECK(sy.mean_dx == Approx(0.0316 / std::sqrt(2.0)).epsilon(1e-9));
}

TEST_CASE("on a pure first-harmonic S-curve the sine and the polynomial remove >= 90% of std(DX)",
          "[compensation]") {
  // e(s) = 0.02 sin(2 pi s). The sine cannot remove all of it: DX is plotted
  // against the MEASURED UX = frac(s + e(s)), which distorts the curve at
  // relative order pi A ~ 6%; noise 1e-4 px per position adds a floor.
  const double A = 0.02;
  const AxisSeries cal = analyse(synth_run(one_d(first_harmonic(A)), 1000.1, 500.0, 1e-4, 11));
  const AxisSeries other = analyse(synth_run(one_d(first_harmonic(A)), 1234.57, 500.0, 1e-4, 12));
  const auto sine = fit_step_model(cal, series("sine"));
  const auto poly = fit_step_model(cal, series("polynomial"));
  CHECK(poly->basis().order == 7);  // the seed's default
  for (const AxisSeries* run : {&cal, &other}) {
    const RunMetrics ms = evaluate(*sine, *run), mp = evaluate(*poly, *run);
    INFO("sine " << ms.step.improvement << ", polynomial " << mp.step.improvement);
    CHECK(ms.step.improvement >= 0.90);
    CHECK(mp.step.improvement >= 0.90);
  }
  // DX_i = e(s_i + h) - e(s_i) = 2 A sin(pi h) cos(2 pi (s_i + h/2)): the
  // fitted sine has that amplitude and phase pi/2 + pi h (to the distortion).
  const auto sp = sine->sine();
  const double h = cal.mean_dx;
  CHECK(sp.amplitude == Approx(2.0 * A * std::sin(kPi * h)).epsilon(0.05));
  CHECK(sp.phase == Approx(kPi / 2 + kPi * h).margin(0.1));
}

TEST_CASE("on a staircase S-curve the polynomial and Fourier beat a single sine in-sample",
          "[compensation]") {
  // Threshold/saturation-like pixel locking (1 + e' >= 0, rich in harmonics),
  // std(DX) ~ 0.028 px as in the seed's 0.0419 px.
  const AxisSeries run = analyse(synth_run(one_d(staircase(3.0)), 1000.1, 500.0, 1e-4, 21));
  REQUIRE(sample_std(run.DX) > 0.02);
  const double sine = evaluate(*fit_step_model(run, series("sine")), run).step.std_after;
  const double poly = evaluate(*fit_step_model(run, series("polynomial")), run).step.std_after;
  const double four = evaluate(*fit_step_model(run, series("fourier", 5)), run).step.std_after;
  INFO("std after: sine " << sine << ", polynomial " << poly << ", fourier(5) " << four);
  CHECK(poly < 0.5 * sine);
  CHECK(four < 0.5 * sine);
}

TEST_CASE("the seed's std(DX) improvement overstates the true-position improvement on a staircase",
          "[compensation]") {
  // docs/physics.md section 3, consequence (1): report both metrics.
  const AxisSeries cal = analyse(synth_run(one_d(staircase(3.0)), 1000.1, 500.0, 1e-4, 31));
  const AxisSeries other = analyse(synth_run(one_d(staircase(3.0)), 1400.33, 500.0, 1e-4, 32));
  const auto step = fit_step_model(cal, series("polynomial"));
  const double seed_metric = evaluate(*step, other).step.improvement;
  const auto pos = integrate_step_model(step, {});
  const RunMetrics m = evaluate(*pos, other);
  REQUIRE(m.position.available);
  INFO("std(DX) improvement " << seed_metric << ", RMS position improvement "
                              << m.position.improvement);
  CHECK(seed_metric > 0.95);
  CHECK(m.position.improvement < seed_metric - 0.05);
  CHECK(m.position.improvement > 0.0);  // it still helps
}

TEST_CASE("integrating the step-domain polynomial reproduces the position bias up to a constant",
          "[compensation]") {
  // Analytic centre-of-gravity bias of a sigma = 0.3 px Gaussian (docs/physics.md section 2.2,
  // section 4, max |bias| 0.054 px), noise-free.
  const auto bias = cog_series(0.3);
  // 85 positions (2.7 px): a non-integer number of pixels, so mean(dx) is
  // biased and the closure fix below has something to do.
  const AxisSeries cal = analyse(synth_run(one_d(bias), 1000.1, 500.0, 0.0, 1, kStep, 85));
  const AxisSeries other = analyse(synth_run(one_d(bias), 1500.77));
  const auto step = fit_step_model(cal, series("polynomial"));
  const auto measured = integrate_step_model(step, {});
  IntegrationParams lin;
  lin.form = "linear";
  const auto linear = integrate_step_model(step, lin);
  // eps(UX_i) against the true errors e_i of another run, mean removed.
  auto misfit = [&](const CompensationModel& m) {
    std::vector<double> d(other.positions());
    double mean = 0.0;
    for (std::size_t i = 0; i < d.size(); ++i) mean += d[i] = m.evaluate(other.ux[i]) - other.error[i];
    mean /= double(d.size());
    double mx = 0.0;
    for (double v : d) mx = std::max(mx, std::abs(v - mean));
    return std::pair{mx, mean};
  };
  const auto [mx_meas, mean_meas] = misfit(*measured);
  const auto [mx_lin, mean_lin] = misfit(*linear);
  INFO("max misfit: measured form " << mx_meas << " px, linear form " << mx_lin
                                     << " px; step bias " << measured->step_bias_px()
                                     << " px, true " << cal.mean_dx - kStep << " px");
  CHECK(mx_meas < 5e-4);            // ~1% of the 0.054 px bias
  CHECK(mx_lin > 5.0 * mx_meas);    // why the default is the "measured" form
  // zero_mean rule: the analytic bias has zero mean over a period.
  CHECK(std::abs(mean_meas) < 2e-4);
  // Periodicity recovers the true step: mean(dx) - h_true = (e_n - e_0) / n.
  CHECK(measured->step_bias_px() == Approx(cal.mean_dx - kStep).margin(1e-5));
  CHECK(std::abs(cal.mean_dx - kStep) > 2e-4);  // (so the check above is not vacuous)
}

TEST_CASE("the integrated step-domain polynomial corrects single centroids of another run",
          "[compensation]") {
  const auto bias = cog_series(0.3);
  const AxisSeries cal = analyse(synth_run(one_d(bias), 1000.1, 500.0, 1e-4, 41));
  const AxisSeries other = analyse(synth_run(one_d(bias), 1500.77, 500.0, 1e-4, 42));
  const auto step = fit_step_model(cal, series("polynomial"));
  IntegrationParams p;
  p.constant = "calibration";
  const auto model = integrate_step_model(step, p, &cal);
  const RunMetrics m = evaluate(*model, other);
  INFO("RMS " << m.position.rms_before << " -> " << m.position.rms_after);
  CHECK(m.position.rms_after < 0.02 * m.position.rms_before);
  CHECK(m.position.max_abs_after < 0.05 * m.position.max_abs_before);
  CHECK(std::abs(m.position.mean_after) < 2e-4);
  // Single centroids, one at a time, through the public correction.
  for (std::size_t i = 0; i < other.positions(); i += 7)
    CHECK(std::abs(correct(*model, other.x[i], 500.0) - other.truth[i]) < 1.5e-3);
  // The seed's metric on the corrected positions improves as much as in the step domain.
  CHECK(m.step.improvement > 0.95);
}

TEST_CASE("a direct position-domain Fourier fit to measured minus true corrects another run",
          "[compensation]") {
  const auto bias = cog_series(0.3);
  const AxisSeries cal = analyse(synth_run(one_d(bias), 1000.1, 500.0, 1e-4, 51));
  const AxisSeries other = analyse(synth_run(one_d(bias), 1100.45, 500.0, 1e-4, 52));
  const auto model = fit_position_model(cal, series("fourier", 5));
  REQUIRE(model->domain() == Domain::Position);
  const RunMetrics m = evaluate(*model, other);
  CHECK(m.position.rms_after < 0.01 * m.position.rms_before);
}

TEST_CASE("the polynomial's power coefficients in UX (seed's Eq. 10 form) equal the scaled fit",
          "[compensation]") {
  const AxisSeries run = analyse(synth_run(one_d(staircase(2.0)), 1000.1));
  const auto poly = fit_step_model(run, series("polynomial"));
  const std::vector<double> m = poly->power_coefficients_in_ux();
  REQUIRE(m.size() == 8);
  for (double u = 0.05; u < 0.95; u += 0.1) {
    double acc = 0.0;
    for (int k = 7; k >= 0; --k) acc = acc * u + m[std::size_t(k)];
    CHECK(acc == Approx(poly->evaluate(u)).margin(1e-12));
  }
}

TEST_CASE("uniform standard errors leave a weighted fit unchanged and a down-weighted outlier is ignored",
          "[compensation]") {
  AxisRun r = synth_run(one_d(cog_series(0.3)), 1000.1, 500.0, 1e-4, 5);
  SeriesFitParams w = series("fourier", 3), u = series("fourier", 3);
  w.weighted = true;
  const auto mu = fit_position_model(analyse(r), u), mw = fit_position_model(analyse(r), w);
  for (std::size_t k = 0; k < mu->coefficients().size(); ++k)
    CHECK(mw->coefficients()[k] == Approx(mu->coefficients()[k]).margin(1e-12));
  // Position 40 is off by 0.05 px but reported with a 1 px standard error.
  AxisRun bad = r;
  bad.position[40] += 0.05;
  bad.std_error[40] = 1.0;
  const AxisSeries sb = analyse(bad), clean = analyse(r);
  const double rw = evaluate(*fit_position_model(sb, w), clean).position.rms_after;
  const double ru = evaluate(*fit_position_model(sb, u), clean).position.rms_after;
  INFO("weighted " << rw << ", unweighted " << ru);
  CHECK(rw < 0.5 * ru);
}

TEST_CASE("the polynomial holds its end values outside the fitted UX range", "[compensation]") {
  // A short run covering UX in [0.20, 0.55] only.
  const AxisSeries run =
      analyse(synth_run(one_d(cog_series(0.3)), 1000.2, 500.0, 0.0, 1, kStep, 12));
  const auto poly = fit_step_model(run, series("polynomial", 3));
  const double lo = poly->stats().u_min, hi = poly->stats().u_max;
  CHECK(poly->evaluate(0.05) == poly->evaluate(lo));
  CHECK(poly->evaluate(0.95) == poly->evaluate(hi));
  CHECK(poly->evaluate(lo + 0.01) != poly->evaluate(lo));
}

TEST_CASE("the 2-D (UX, UY) model beats 1-D models when the x bias depends on UY (analytic)",
          "[compensation]") {
  // e(u, v) = (0.03 + 0.02 cos 2 pi v) sin 2 pi u + 0.01 cos(2 pi v) sin 4 pi u.
  const Bias2D bias = [](double u, double v) {
    return (0.03 + 0.02 * std::cos(2 * kPi * v)) * std::sin(2 * kPi * u) +
           0.01 * std::cos(2 * kPi * v) * std::sin(4 * kPi * u);
  };
  std::vector<AxisSeries> cal;
  for (int k = 0; k < 4; ++k)
    cal.push_back(analyse(synth_run(bias, 1000.1 + 0.011 * k, 500.0 + 0.25 * k, 1e-4, 60 + k)));
  Fourier2dParams p2;
  p2.harmonics_u = 5;
  p2.harmonics_v = 1;
  const auto m2 = fit_fourier2d(cal, p2);
  const auto m1 = fit_position_model(cal, series("fourier", 5));
  const auto mp = fit_position_model(cal, series("polynomial"));
  for (double v : {0.1, 0.4, 0.6, 0.9}) {  // none of them a calibration UY
    const AxisSeries val = analyse(synth_run(bias, 1300.37, 700.0 + v, 1e-4, 70));
    const double r2 = evaluate(*m2, val).position.rms_after;
    const double r1 = evaluate(*m1, val).position.rms_after;
    const double rp = evaluate(*mp, val).position.rms_after;
    INFO("UY " << v << ": 2-D " << r2 << ", 1-D fourier " << r1 << ", 1-D polynomial " << rp);
    CHECK(r2 < 0.1 * r1);
    CHECK(r2 < 0.1 * rp);
  }
}

TEST_CASE("the 2-D model beats 1-D models on a thresholded, saturated centre of gravity",
          "[compensation]") {
  // Hu 2017 Eq. 1-3 on a pixel-integrated Gaussian (sigma 0.45 px, peak
  // ~430 DN clipped at 255, threshold 60 DN): which pixels pass the threshold
  // depends on UY, so the x S-curve does. Calibration at UY = k/8.
  std::vector<AxisSeries> cal;
  for (int k = 0; k < 8; ++k) cal.push_back(thresholded_run(1000.1 + 0.013 * k, k / 8.0));
  Fourier2dParams p2;
  p2.harmonics_u = 5;
  p2.harmonics_v = 3;
  const auto m2 = fit_fourier2d(cal, p2);
  const auto m1 = fit_position_model(cal, series("fourier", 5));
  const auto mp = fit_position_model(cal, series("polynomial"));
  for (double v : {0.1, 0.4, 0.8}) {
    const AxisSeries val = thresholded_run(1300.37, v);
    const RunMetrics a2 = evaluate(*m2, val), a1 = evaluate(*m1, val), ap = evaluate(*mp, val);
    INFO("UY " << v << ": RMS before " << a2.position.rms_before << ", 2-D "
               << a2.position.rms_after << ", 1-D fourier " << a1.position.rms_after
               << ", 1-D polynomial " << ap.position.rms_after);
    CHECK(a2.position.rms_after < 0.6 * a1.position.rms_after);
    CHECK(a2.position.rms_after < 0.6 * ap.position.rms_after);
    CHECK(a2.position.rms_after < 0.5 * a2.position.rms_before);
    CHECK(a2.step.std_after < a1.step.std_after);
  }
}

TEST_CASE("the 2-D model does no worse than 1-D when the bias does not depend on UY",
          "[compensation]") {
  std::vector<AxisSeries> cal;
  for (int k = 0; k < 4; ++k)
    cal.push_back(analyse(
        synth_run(one_d(cog_series(0.3)), 1000.1 + 0.011 * k, 500.0 + 0.25 * k, 1e-4, 80 + k)));
  Fourier2dParams p2;
  p2.harmonics_u = 5;
  const auto m2 = fit_fourier2d(cal, p2);
  const auto m1 = fit_position_model(cal, series("fourier", 5));
  const AxisSeries val = analyse(synth_run(one_d(cog_series(0.3)), 1300.37, 700.6, 1e-4, 90));
  const double r2 = evaluate(*m2, val).position.rms_after;
  const double r1 = evaluate(*m1, val).position.rms_after;
  INFO("2-D " << r2 << ", 1-D " << r1);
  CHECK(r2 < 1.5 * r1);
  CHECK(r2 < 0.01 * evaluate(*m2, val).position.rms_before);
}

TEST_CASE("compensate() corrects x with the x model and y with the y model", "[compensation]") {
  const auto bias = cog_series(0.3);
  const AxisSeries rx = analyse(synth_run(one_d(bias), 1000.1, 300.0, 0.0, 1, kStep, 95, Axis::X));
  const AxisSeries ry = analyse(synth_run(one_d(bias), 800.2, 100.0, 0.0, 1, kStep, 95, Axis::Y));
  CorrectionSet set;
  set.x = fit_position_model(rx, series("fourier", 5));
  set.y = fit_position_model(ry, series("fourier", 5));
  std::vector<Point2> truth, meas;
  for (int i = 0; i < 50; ++i) {
    const Point2 t{50.0 + 0.137 * i, 70.0 + 0.291 * i};
    truth.push_back(t);
    meas.push_back({t.x + bias(subpixel(t.x)), t.y + bias(subpixel(t.y))});
  }
  const std::vector<Point2> out = compensate(set, meas);
  double se0 = 0.0, se1 = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    CHECK(out[i].x == correct(*set.x, meas[i].x, meas[i].y));
    CHECK(out[i].y == correct(*set.y, meas[i].y, meas[i].x));
    se0 += std::pow(meas[i].x - truth[i].x, 2) + std::pow(meas[i].y - truth[i].y, 2);
    se1 += std::pow(out[i].x - truth[i].x, 2) + std::pow(out[i].y - truth[i].y, 2);
  }
  CHECK(se1 < 1e-4 * se0);
  // A single x model leaves y unchanged.
  const std::vector<Point2> only_x = compensate(*set.x, meas);
  CHECK(only_x[3].y == meas[3].y);
  CHECK(only_x[3].x == out[3].x);
  // The y model cannot serve as the x correction.
  CorrectionSet wrong;
  wrong.x = set.y;
  CHECK_THROWS_AS(compensate(wrong, meas), ParamError);
}

// ---- bad input -------------------------------------------------------------

namespace {
template <class F>
std::string param_error_key(F&& f) {
  try {
    f();
  } catch (const ParamError& e) {
    return e.key();
  }
  return "<no ParamError>";
}
template <class F>
std::string error_text(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "<no exception>";
}
}  // namespace

TEST_CASE("too few positions for the polynomial order is a clear error", "[compensation]") {
  // 8 positions = 7 steps < 8 coefficients of a 7th-order polynomial.
  const AxisSeries run = analyse(synth_run(one_d(cog_series(0.3)), 1000.1, 500.0, 0.0, 1, 0.1, 8));
  CHECK(param_error_key([&] { fit_step_model(run, series("polynomial", 7)); }) == "order");
  CHECK_THAT(error_text([&] { fit_step_model(run, series("polynomial", 7)); }),
             Catch::Contains("too few points") && Catch::Contains("7 points, 8 coefficients"));
  CHECK(param_error_key([&] { fit_step_model(run, series("fourier", 4)); }) == "harmonics");
  CHECK_NOTHROW(fit_step_model(run, series("polynomial", 5)));
  // An order larger than the parameter range.
  CHECK(param_error_key([&] { fit_step_model(run, series("polynomial", 25)); }) == "order");
  CHECK(param_error_key([&] { fit_step_model(run, series("spline")); }) == "method");
}

TEST_CASE("too few positions, zero step and non-finite input are clear errors", "[compensation]") {
  AxisRun two;
  two.position = {1.0, 1.1};
  CHECK(param_error_key([&] { analyse(two); }) == "position");
  AxisRun still;
  still.position = std::vector<double>(20, 10.25);
  CHECK(param_error_key([&] { analyse(still); }) == "position");
  CHECK_THAT(error_text([&] { analyse(still); }), Catch::Contains("zero step"));
  AxisRun nan = synth_run(one_d(cog_series(0.3)), 1000.1);
  nan.position[17] = std::nan("");
  CHECK_THAT(error_text([&] { analyse(nan); }), Catch::Contains("position: entry 17 is not finite"));
  AxisRun bad_truth = synth_run(one_d(cog_series(0.3)), 1000.1);
  bad_truth.truth.pop_back();
  CHECK(param_error_key([&] { analyse(bad_truth); }) == "truth");
  AxisRun bad_se = synth_run(one_d(cog_series(0.3)), 1000.1, 500.0, 1e-4);
  bad_se.std_error[3] = 0.0;
  CHECK(param_error_key([&] { analyse(bad_se); }) == "std_error");
}

TEST_CASE("fits refuse data that cannot determine them", "[compensation]") {
  const AxisSeries no_truth = [] {
    AxisRun r = synth_run(one_d(cog_series(0.3)), 1000.1);
    r.truth.clear();
    return analyse(r);
  }();
  CHECK(param_error_key([&] { fit_position_model(no_truth, series("sine")); }) == "truth");
  CHECK(param_error_key([&] {
          SeriesFitParams p = series("sine");
          p.weighted = true;
          fit_step_model(no_truth, p);
        }) == "weighted");
  // Two calibration UY values cannot determine a first harmonic in UY (3 terms).
  std::vector<AxisSeries> cal;
  for (int k = 0; k < 2; ++k)
    cal.push_back(analyse(synth_run(one_d(cog_series(0.3)), 1000.1, 500.0 + 0.5 * k)));
  CHECK(param_error_key([&] { fit_fourier2d(cal, {}); }) == "harmonics_v");
  // Step-domain runs of different steps are not pooled.
  std::vector<AxisSeries> mixed{analyse(synth_run(one_d(cog_series(0.3)), 1000.1)),
                                analyse(synth_run(one_d(cog_series(0.3)), 1000.1, 500.0, 0.0, 1,
                                                  2.0 * kStep))};
  CHECK(param_error_key([&] { fit_step_model(mixed, series("sine")); }) == "runs");
  // A step model cannot correct single centroids until integrated.
  const auto step = fit_step_model(mixed[0], series("sine"));
  CHECK(param_error_key([&] { correct(*step, 1.2, 3.4); }) == "domain");
  // On a strong staircase the step fit predicts a stalled centroid: the
  // "measured" integration refuses, the "linear" one works.
  const AxisSeries stair = analyse(synth_run(one_d(staircase(6.0)), 1000.1));
  const auto sp = fit_step_model(stair, series("polynomial"));
  CHECK(param_error_key([&] { integrate_step_model(sp, {}); }) == "form");
  IntegrationParams lin;
  lin.form = "linear";
  CHECK_NOTHROW(integrate_step_model(sp, lin));
}
