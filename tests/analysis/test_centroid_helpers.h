#pragma once
// Test-only image synthesis for the centroiding tests: pixel-integrated
// Gaussian stars written with std::erf (independent of optics/detector), and
// Poisson / normal noise from core's CounterRng.
#include <cmath>
#include <cstdint>
#include <vector>

#include "starsim/core/image.h"
#include "starsim/core/rng.h"

namespace starsim::analysis::test {

// Fraction of a 1-D unit Gaussian (centre c, width s) on pixel k, i.e. on
// [k - 0.5, k + 0.5). Written in |k - c| so that it is exactly symmetric.
inline double pixel_fraction(int k, double c, double s) {
  const double d = std::abs(k - c), r = 1.0 / (s * std::sqrt(2.0));
  return 0.5 * (std::erf((d + 0.5) * r) - std::erf((d - 0.5) * r));
}

// Expected image (double) of a star of total `flux` at full-frame (x, y) on
// window w, plus a constant `background` per pixel.
inline ImageD star_model(const Window& w, double x, double y, double flux, double sigma,
                         double background = 0.0) {
  ImageD img(w);
  std::vector<double> px(std::size_t(w.width)), py(std::size_t(w.height));
  for (int i = 0; i < w.width; ++i) px[std::size_t(i)] = pixel_fraction(w.x0 + i, x, sigma);
  for (int j = 0; j < w.height; ++j) py[std::size_t(j)] = pixel_fraction(w.y0 + j, y, sigma);
  for (int j = 0; j < w.height; ++j)
    for (int i = 0; i < w.width; ++i)
      img(i, j) = background + flux * px[std::size_t(i)] * py[std::size_t(j)];
  return img;
}

inline ImageF star_image(const Window& w, double x, double y, double flux, double sigma,
                         double background = 0.0) {
  return convert<float>(star_model(w, x, y, flux, sigma, background));
}

// Poisson deviate: Knuth's product method for small means, Hormann's PTRS
// transformed rejection (Hormann 1993, as in numpy) for mean >= 10.
inline double poisson(CounterRng& rng, double lam) {
  if (lam <= 0.0) return 0.0;
  if (lam < 10.0) {
    const double L = std::exp(-lam);
    double p = 1.0;
    int k = -1;
    do {
      ++k;
      p *= rng.uniform();
    } while (p > L);
    return k;
  }
  const double slam = std::sqrt(lam), loglam = std::log(lam);
  const double b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  const double invalpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double U = rng.uniform() - 0.5, V = rng.uniform();
    const double us = 0.5 - std::abs(U);
    const double k = std::floor((2.0 * a / us + b) * U + lam + 0.43);
    if (us >= 0.07 && V <= vr) return k;
    if (k < 0.0 || (us < 0.013 && V > us)) continue;
    if (std::log(V) + std::log(invalpha) - std::log(a / (us * us) + b) <=
        -lam + k * loglam - std::lgamma(k + 1.0))
      return k;
  }
}

// A linear camera for the tests: electrons -> DN.
struct TestCamera {
  double gain_dn_per_e = 1.0;
  double offset_dn = 0.0;
  double read_noise_e = 0.0;
  bool quantize = false;
  int frame_width = 4096;  // for the pixel index y * width + x
};

// One noisy frame from expected electrons `mu_e` (full-frame positions in its window).
inline ImageF noisy_frame(const ImageD& mu_e, const TestCamera& cam, std::uint64_t seed,
                          std::uint32_t frame) {
  ImageF out(mu_e.width(), mu_e.height(), 0.0f, mu_e.origin_x(), mu_e.origin_y());
  for (int j = 0; j < mu_e.height(); ++j)
    for (int i = 0; i < mu_e.width(); ++i) {
      const std::uint64_t pix = std::uint64_t(mu_e.origin_y() + j) * std::uint64_t(cam.frame_width) +
                                std::uint64_t(mu_e.origin_x() + i);
      CounterRng shot(seed, Stream::Shot, frame, pix), read(seed, Stream::Read, frame, pix);
      double e = poisson(shot, mu_e(i, j)) + cam.read_noise_e * read.normal();
      double dn = cam.offset_dn + cam.gain_dn_per_e * e;
      if (cam.quantize) dn = std::round(dn);
      out(i, j) = float(dn);
    }
  return out;
}

inline double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}
inline double std_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

}  // namespace starsim::analysis::test
