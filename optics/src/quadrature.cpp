// Gauss-Legendre nodes and weights, 1..64 points, by Newton iteration on the
// Legendre recurrence (Numerical Recipes 3rd ed., routine gauleg).
#include "starsim/optics/quadrature.h"

#include <array>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace starsim::optics {
namespace {

constexpr int kMaxOrder = 64;

struct RuleStore {
  std::array<std::vector<double>, kMaxOrder + 1> x, w;
  std::array<GaussLegendreRule, kMaxOrder + 1> rules;
  RuleStore() {
    for (int n = 1; n <= kMaxOrder; ++n) {
      x[n].resize(n);
      w[n].resize(n);
      for (int i = 0; i < (n + 1) / 2; ++i) {
        // Initial guess (Tricomi), then Newton on P_n(z) = 0.
        double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0.0;
        for (int it = 0; it < 100; ++it) {
          double p1 = 1.0, p2 = 0.0;
          for (int j = 1; j <= n; ++j) {  // (j) P_j = (2j-1) z P_{j-1} - (j-1) P_{j-2}
            const double p3 = p2;
            p2 = p1;
            p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
          }
          dp = n * (z * p1 - p2) / (z * z - 1.0);  // P_n'(z)
          const double dz = p1 / dp;
          z -= dz;
          if (std::abs(dz) < 1e-16) break;
        }
        // Recompute P_n' at the converged node for the weight 2 / ((1 - z^2) P_n'^2).
        double p1 = 1.0, p2 = 0.0;
        for (int j = 1; j <= n; ++j) {
          const double p3 = p2;
          p2 = p1;
          p1 = ((2.0 * j - 1.0) * z * p2 - (j - 1.0) * p3) / j;
        }
        dp = n * (z * p1 - p2) / (z * z - 1.0);
        const double wi = 2.0 / ((1.0 - z * z) * dp * dp);
        x[n][i] = -z;
        x[n][n - 1 - i] = z;
        w[n][i] = w[n][n - 1 - i] = wi;
      }
      if (n % 2 == 1) x[n][n / 2] = 0.0;
      rules[n] = {x[n], w[n]};
    }
  }
};

}  // namespace

const GaussLegendreRule& gauss_legendre(int n) {
  static const RuleStore store;
  if (n < 1 || n > kMaxOrder) throw std::out_of_range("gauss_legendre: order must be 1..64");
  return store.rules[n];
}

}  // namespace starsim::optics
