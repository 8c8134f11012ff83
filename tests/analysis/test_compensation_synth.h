#pragma once
// Synthetic micro-step runs for the compensation tests, built from analytic
// S-curves (no renderer): true positions s_i = s_0 + i h, measured
// x_i = s_i + e(s_i) (+ optional Gaussian noise from CounterRng).
#include "starsim/analysis/microstep_data.h"
#include "starsim/core/rng.h"

#include <cmath>
#include <cstdint>
#include <functional>

namespace starsim::analysis::test {

inline constexpr double kPi = 3.141592653589793238462643383279502884;
// The seed's micro-step: 1 arcsec at ~31.6 arcsec/px, ~95 positions over ~3 px.
inline constexpr double kStep = 0.0316;
inline constexpr int kPositions = 95;

// Bias along the axis as a function of the true sub-pixel coordinate along
// it (u) and across it (v).
using Bias2D = std::function<double(double u, double v)>;

// One run along `axis`; across the motion the star sits at true coordinate
// `across_true` (measured without bias). noise_px > 0 adds N(0, noise_px^2)
// keyed by (seed, Stream::User, frame 0, item = position index).
inline AxisRun synth_run(const Bias2D& bias, double s0, double across_true = 500.0,
                         double noise_px = 0.0, std::uint64_t seed = 1, double step = kStep,
                         int positions = kPositions, Axis axis = Axis::X) {
  AxisRun r;
  r.axis = axis;
  const double v = across_true - std::floor(across_true);
  for (int i = 0; i < positions; ++i) {
    const double s = s0 + i * step;
    double x = s + bias(s - std::floor(s), v);
    if (noise_px > 0.0) {
      CounterRng rng(seed, Stream::User, 0, std::uint64_t(i));
      x += noise_px * rng.normal();
    }
    r.position.push_back(x);
    r.truth.push_back(s);
    r.across.push_back(across_true);
    if (noise_px > 0.0) r.std_error.push_back(noise_px);
  }
  return r;
}

inline Bias2D one_d(std::function<double(double)> f) {
  return [f](double u, double) { return f(u); };
}

// Pure first harmonic e(u) = A sin(2 pi u) of the true position (monotone,
// 1 + e' >= 0, for 2 pi A <= 1).
inline std::function<double(double)> first_harmonic(double A) {
  return [A](double u) { return A * std::sin(2.0 * kPi * u); };
}

// docs/physics.md section 2.2 with ff = 1: centre-of-gravity bias of a sampled
// Gaussian of width sigma, bias(u) = sum_k (-1)^k/(pi k) exp(-2 pi^2 sigma^2 k^2) sin(2 pi k u).
inline std::function<double(double)> cog_series(double sigma) {
  return [sigma](double u) {
    double b = 0.0;
    for (int k = 1; k <= 40; ++k)
      b += ((k % 2) ? -1.0 : 1.0) / (kPi * k) * std::exp(-2.0 * kPi * kPi * sigma * sigma * k * k) *
           std::sin(2.0 * kPi * k * u);
    return b;
  };
}

// Staircase: the centroid sticks near pixel centres, as under a high
// threshold and saturation. With w = frac(s + 1/2) - 1/2 in [-1/2, 1/2) the
// measured offset from the pixel centre is sign(w)|2w|^p / 2, so
// 1 + e' = p |2w|^(p-1) >= 0 (a centre of gravity never moves backwards) and
// the curve is rich in harmonics. p = 3 gives std(DX) ~ 0.028 px at the
// seed's step, near the seed's 0.0419 px.
inline std::function<double(double)> staircase(double p) {
  return [p](double u) {
    const double w = (u + 0.5) - std::floor(u + 0.5) - 0.5;
    return 0.5 * std::copysign(std::pow(std::abs(2.0 * w), p), w) - w;
  };
}

}  // namespace starsim::analysis::test
