#pragma once
// Helpers shared by the optics tests.
#include <string>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/optics/psf.h"
#include "starsim/optics/quadrature.h"

namespace optics_test {

// Key of the ParamError thrown by f, or "<none>".
template <class F>
std::string param_error_key(F&& f) {
  try {
    f();
  } catch (const starsim::ParamError& e) {
    return e.key();
  }
  return "<none>";
}

// Independent reference: tensor Gauss-Legendre of g(x, y) over a rectangle,
// n nodes on m x m cells.
template <class G>
double integrate_2d(G&& g, double x0, double x1, double y0, double y1, int n, int m) {
  return starsim::optics::integrate_gl(
      [&](double y) {
        return starsim::optics::integrate_gl([&](double x) { return g(x, y); }, x0, x1, n, m);
      },
      y0, y1, n, m);
}

// integrate_grid over a square window of half-width `half` px around pixel (ix, iy).
struct Grid {
  int x0, y0, w, h;
  std::vector<double> v;
  double sum() const {
    double s = 0;
    for (double x : v) s += x;
    return s;
  }
  double at(int x, int y) const { return v[std::size_t(y - y0) * w + (x - x0)]; }
};

inline Grid render(const starsim::optics::Psf& psf, double cx, double cy, int half,
                   const starsim::optics::PixelAperture& ap = {}) {
  Grid g{int(cx) - half, int(cy) - half, 2 * half + 1, 2 * half + 1, {}};
  g.v.resize(std::size_t(g.w) * g.h);
  psf.integrate_grid(cx, cy, ap, g.x0, g.y0, g.w, g.h, g.v.data());
  return g;
}

}  // namespace optics_test
