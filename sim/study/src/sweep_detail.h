#pragma once
// What the sweep's reduce (findings) and report (heat maps) share.
#include <cmath>

namespace starsim::study::detail {

// The sign of a - b when the difference is significant: more than 2 combined
// standard errors (a missing one counts 0) and more than 1% of |scale|; 0
// otherwise, and when a mean is not finite.
inline int significant_difference(double a, double se_a, double b, double se_b, double scale) {
  if (!std::isfinite(a) || !std::isfinite(b)) return 0;
  const double d = a - b;
  const double se = std::sqrt((std::isfinite(se_a) ? se_a * se_a : 0) + (std::isfinite(se_b) ? se_b * se_b : 0));
  if (std::abs(d) > 2 * se && std::abs(d) > 0.01 * std::abs(scale)) return d > 0 ? 1 : -1;
  return 0;
}

}  // namespace starsim::study::detail
