#include "starsim/core/image.h"

#include <algorithm>

namespace starsim {

Window Window::intersect(const Window& o) const {
  const int ax = std::max(x0, o.x0), ay = std::max(y0, o.y0);
  const int bx = std::min(x1(), o.x1()), by = std::min(y1(), o.y1());
  if (bx <= ax || by <= ay) return {ax, ay, 0, 0};
  return {ax, ay, bx - ax, by - ay};
}

}  // namespace starsim
