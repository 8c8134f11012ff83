#include "starsim/detector/full_well.h"

#include <cmath>

#include "starsim/core/error.h"

namespace starsim::detector {

void FullWellParams::validate() const {
  require(full_well_e > 0.0, "full_well_e", "must be > 0 (inf for no clipping)");
}

void bloom_column(double* column, std::ptrdiff_t stride, int height, double full_well,
                  bool integer_split, int* work) {
  // Nodes 1..height are the pixels, 0 and height + 1 the two edges (sinks).
  // up[j] / dn[j] link a full pixel to its neighbour; find() follows the links
  // (with path halving) to the nearest pixel that still has room, or an edge.
  const int n = height;
  const double C = full_well;
  int* up = work;
  int* dn = work + (n + 2);
  up[0] = dn[0] = 0;
  up[n + 1] = dn[n + 1] = n + 1;
  bool any = false;
  for (int j = 1; j <= n; ++j) {
    const double v = column[std::ptrdiff_t(j - 1) * stride];
    const bool full = !(v < C);
    up[j] = full ? j - 1 : j;
    dn[j] = full ? j + 1 : j;
    any = any || v > C;
  }
  if (!any) return;
  auto at = [&](int j) -> double& { return column[std::ptrdiff_t(j - 1) * stride]; };
  auto find = [](int* link, int j) {
    while (link[j] != j) {
      link[j] = link[link[j]];
      j = link[j];
    }
    return j;
  };
  // Moves up to `charge` into the pixels reached from `j` along `link`; returns what is left.
  auto spill = [&](int* link, int j, int step, double charge) {
    for (j = find(link, j); charge > 0.0 && j >= 1 && j <= n; j = find(link, j + step)) {
      double& q = at(j);
      const double room = C - q;
      if (charge < room) {
        q += charge;
        return 0.0;
      }
      charge -= room;
      q = C;
      up[j] = j - 1;
      dn[j] = j + 1;
    }
    return charge;  // reached the edge: lost
  };
  for (int j = 1; j <= n; ++j) {
    double& q = at(j);
    if (!(q > C)) continue;
    const double excess = q - C;
    q = C;
    const double to_up = integer_split ? std::floor(0.5 * excess) : 0.5 * excess;
    spill(up, j - 1, -1, to_up);
    spill(dn, j + 1, +1, excess - to_up);
  }
}

}  // namespace starsim::detector
