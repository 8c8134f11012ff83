#include <catch2/catch.hpp>

#include "starsim/core/image.h"

using starsim::Image;
using starsim::Window;

TEST_CASE("Window intersection is the common rectangle, empty when disjoint", "[core]") {
  const Window a{0, 0, 10, 10}, b{5, -2, 10, 4};
  CHECK(a.intersect(b) == Window{5, 0, 5, 2});
  CHECK(a.intersect(Window{20, 20, 3, 3}).empty());
  CHECK(a.contains(9, 9));
  CHECK_FALSE(a.contains(10, 0));
}

TEST_CASE("Image is row-major with row 0 first and keeps its full-frame origin", "[core]") {
  Image<int> img(4, 3, 0, 10, 20);
  img(1, 2) = 7;
  CHECK(img.data()[2 * 4 + 1] == 7);
  CHECK(img.row(2)[1] == 7);
  CHECK(img.window() == Window{10, 20, 4, 3});
  const auto c = starsim::crop(img, Window{11, 21, 2, 2});
  CHECK(c.origin_x() == 11);
  CHECK(c(0, 1) == 7);
  CHECK_THROWS(starsim::crop(img, Window{0, 0, 2, 2}));
}
