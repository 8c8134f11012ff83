// Field-dependent compensation models (compensation_field.h) on noise-free
// synthetic runs whose S-curve coefficients are known smooth functions of the
// field position: the joint fit on a 3 x 3 calibration grid must recover the
// coefficient field exactly, and so predict the model anywhere in the field.
#include "starsim/analysis/compensation_field.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/core/error.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

using namespace starsim::analysis;
using starsim::ParamError;

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Known coefficient field: e(u, v; fx, fy) = a1 sin 2pi u + b1 cos 2pi u + c + d (cos 2pi u) (sin 2pi v),
// each coefficient a quadratic of (fx, fy) / 8 deg.
struct Truth {
  double fx, fy;
  double p() const { return fx / 8.0; }
  double q() const { return fy / 8.0; }
  double a1() const { return 0.030 + 0.010 * p() - 0.020 * q() * q() + 0.005 * p() * q(); }
  double b1() const { return -0.010 + 0.015 * p() * p(); }
  double c() const { return 0.002 * q(); }
  double d() const { return 0.004 + 0.003 * p() - 0.002 * q(); }
  double e(double u, double v, bool two_d) const {
    double r = a1() * std::sin(kTwoPi * u) + b1() * std::cos(kTwoPi * u) + c();
    if (two_d) r += d() * std::cos(kTwoPi * u) * std::sin(kTwoPi * v);
    return r;
  }
};

// A run along x of 60 positions of 0.0473 px (measured positions given, truth = measured - e).
AxisSeries run_at(const Truth& t, double start, double across, bool two_d) {
  AxisRun r;
  r.axis = Axis::X;
  for (int i = 0; i < 60; ++i) {
    const double x = 512.0 + start + 0.0473 * i;
    r.position.push_back(x);
    r.across.push_back(across);
    r.truth.push_back(x - t.e(subpixel(x), subpixel(across), two_d));
  }
  return analyse(r);
}

}  // namespace

TEST_CASE("a field-dependent position model recovers a known smooth coefficient field exactly on noise-free data",
          "[compensation][field]") {
  std::vector<AxisSeries> series;
  std::vector<FieldRun> runs;
  const double cal[3] = {-8.0, 0.0, 8.0};
  series.reserve(9);
  for (double fy : cal)
    for (double fx : cal) series.push_back(run_at({fx, fy}, 0.1 + 0.01 * fx, 300.4, false));
  for (std::size_t k = 0; k < 9; ++k) runs.push_back({&series[k], cal[k % 3], cal[k / 3]});
  FieldFitParams p;
  p.method = "position";
  p.series.harmonics = 1;
  p.field_degree = 2;
  p.scale_x_deg = p.scale_y_deg = 8.0;
  const auto m = fit_field_model(runs, p);
  CHECK(m->stats().rms_residual < 1e-12);
  // Off the calibration grid: the model at (5, -3) deg is the truth's model there.
  for (auto [fx, fy] : {std::pair{5.0, -3.0}, std::pair{-7.0, 6.5}, std::pair{2.0, 2.0}}) {
    const Truth t{fx, fy};
    const ModelPtr at = m->at(fx, fy);
    CHECK(at->domain() == Domain::Position);
    for (double u = 0.0; u < 1.0; u += 0.05) CHECK(at->evaluate(u) == Approx(t.e(u, 0.0, false)).margin(1e-12));
    const AxisSeries s = run_at(t, 0.37, 300.4, false);
    const RunMetrics rm = evaluate(*at, s);
    CHECK(rm.position.rms_after < 1e-12);
    CHECK(rm.position.rms_before > 1e-3);
  }
}

TEST_CASE("a field-dependent 2-D (UX, UY) model recovers a known coefficient field exactly", "[compensation][field]") {
  std::vector<AxisSeries> series;
  std::vector<FieldRun> runs;
  const double cal[3] = {-8.0, 0.0, 8.0};
  series.reserve(27);
  for (double fy : cal)
    for (double fx : cal)
      for (double v : {0.125, 0.458, 0.792}) series.push_back(run_at({fx, fy}, 0.2, 300.0 + v, true));
  for (std::size_t k = 0; k < series.size(); ++k) runs.push_back({&series[k], cal[(k / 3) % 3], cal[k / 9]});
  FieldFitParams p;
  p.method = "fourier2d";
  p.fourier2d.harmonics_u = 1;
  p.fourier2d.harmonics_v = 1;
  p.scale_x_deg = p.scale_y_deg = 8.0;
  const auto m = fit_field_model(runs, p);
  CHECK(m->stats().rms_residual < 1e-12);
  const Truth t{4.0, -6.0};
  const ModelPtr at = m->at(4.0, -6.0);
  CHECK(at->uses_across());
  for (double u = 0.0; u < 1.0; u += 0.1)
    for (double v = 0.0; v < 1.0; v += 0.1) CHECK(at->evaluate(u, v) == Approx(t.e(u, v, true)).margin(1e-12));
}

TEST_CASE("a field polynomial with more terms than calibration points is refused naming field_degree",
          "[compensation][field]") {
  std::vector<AxisSeries> series;
  std::vector<FieldRun> runs;
  series.reserve(3);
  for (double fx : {-8.0, 0.0, 8.0}) series.push_back(run_at({fx, 0.0}, 0.1, 300.4, false));
  for (std::size_t k = 0; k < 3; ++k) runs.push_back({&series[k], -8.0 + 8.0 * double(k), 0.0});
  FieldFitParams p;
  p.method = "position";
  p.field_degree = 2;  // 6 terms, 3 points
  try {
    fit_field_model(runs, p);
    FAIL("no error");
  } catch (const ParamError& e) {
    CHECK(e.key() == "field_degree");
    CHECK_THAT(e.reason(), Catch::Contains("6 terms") && Catch::Contains("3 distinct field points"));
  }
  p.method = "integrated";
  CHECK_THROWS_AS(fit_field_model(runs, p), ParamError);
}
