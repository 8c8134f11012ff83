#pragma once
// Small statistics helpers shared by the detector tests.
#include <cmath>
#include <cstddef>
#include <vector>

#include "starsim/core/image.h"

namespace starsim::detector::test {

struct Moments {
  double mean = 0, var = 0;  // var: unbiased sample variance
};

template <class It>
Moments moments(It begin, It end) {
  double n = 0, s = 0, s2 = 0;
  for (It it = begin; it != end; ++it) {
    n += 1;
    s += double(*it);
  }
  const double m = s / n;
  for (It it = begin; it != end; ++it) s2 += (double(*it) - m) * (double(*it) - m);
  return {m, s2 / (n - 1)};
}

template <class T>
Moments moments(const Image<T>& im) {
  return moments(im.data(), im.data() + im.size());
}

// Least-squares slope and intercept of y on x.
inline void fit_line(const std::vector<double>& x, const std::vector<double>& y, double& slope,
                     double& intercept) {
  const double n = double(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  intercept = (sy - slope * sx) / n;
}

// Poisson pmf P(X = k) for mean mu.
inline double poisson_pmf(double mu, double k) {
  return std::exp(-mu + k * std::log(mu) - std::lgamma(k + 1.0));
}

}  // namespace starsim::detector::test
