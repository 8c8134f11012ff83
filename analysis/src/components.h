#pragma once
// Internal: 8-connected components of the pixels passing a test, shared by
// segment.cpp and extract.cpp.
#include <algorithm>
#include <vector>

#include "starsim/core/image.h"

namespace starsim::analysis::detail {

// 8-connected components of the pixels at or above `thr`: the classic two
// passes with union-find (Rosenfeld & Pfaltz 1966; Wu, Otoo & Suzuki 2009),
// labels 1..n-1 numbered in raster order of each component's first pixel,
// 0 = background. Returns n (the number of labels including the background).
struct Component {
  int area = 0, x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // bounding box [x0, x1] x [y0, y1]
};

template <class Above>
int label_components(const ImageF& img, const Above& above, std::vector<int>& lab, std::vector<Component>& comp) {
  const int W = img.width(), H = img.height();
  lab.assign(std::size_t(W) * std::size_t(H), 0);
  std::vector<int> parent{0};
  auto find = [&](int a) {
    while (parent[std::size_t(a)] != a) a = parent[std::size_t(a)] = parent[std::size_t(parent[std::size_t(a)])];
    return a;
  };
  auto unite = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);
    return std::min(a, b);
  };
  for (int y = 0; y < H; ++y) {
    const float* src = img.row(y);
    int* row = lab.data() + std::size_t(y) * std::size_t(W);
    const int* up = y > 0 ? row - W : nullptr;
    for (int x = 0; x < W; ++x) {
      if (!above(x, y, src[x])) continue;
      int l = 0;
      auto join = [&](int n) {
        if (n) l = l ? unite(l, n) : find(n);
      };
      if (x > 0) join(row[x - 1]);
      if (up) {
        if (x > 0) join(up[x - 1]);
        join(up[x]);
        if (x + 1 < W) join(up[x + 1]);
      }
      if (!l) {
        l = int(parent.size());
        parent.push_back(l);
      }
      row[x] = l;
    }
  }
  // Final labels in raster order of first appearance, and the statistics.
  std::vector<int> final_of(parent.size(), 0);
  comp.assign(1, Component{});
  for (int y = 0; y < H; ++y) {
    int* row = lab.data() + std::size_t(y) * std::size_t(W);
    for (int x = 0; x < W; ++x) {
      if (!row[x]) continue;
      const int r = find(row[x]);
      int& f = final_of[std::size_t(r)];
      if (!f) {
        f = int(comp.size());
        comp.push_back({0, x, y, x, y});
      }
      row[x] = f;
      Component& c = comp[std::size_t(f)];
      ++c.area;
      c.x0 = std::min(c.x0, x);
      c.x1 = std::max(c.x1, x);
      c.y1 = y;  // rows are visited in order
    }
  }
  return int(comp.size());
}

}  // namespace starsim::analysis::detail
