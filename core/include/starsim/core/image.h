#pragma once
// Image<T>: a row-major 2-D pixel array with an origin in full-frame pixel
// coordinates. Pixel convention (docs/physics.md section 1): 0-based, x = column,
// y = row, pixel (i, j) centred at (x, y) = (i, j), covering
// [i-0.5, i+0.5) x [j-0.5, j+0.5). A window (ROI) image keeps the full-frame
// position of its pixel (0, 0) in origin_x/origin_y, so positions measured on
// it are full-frame positions after adding the origin.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

namespace starsim {

// Full-frame pixel coordinates (origins, window corners) lie within
// +-kMaxCoordinatePx and sizes are at most that, so x0 + width never
// overflows an int.
inline constexpr int kMaxCoordinatePx = 1 << 30;

// A rectangle of whole pixels in full-frame coordinates.
struct Window {
  int x0 = 0, y0 = 0;        // first column / row
  int width = 0, height = 0; // size in pixels
  int x1() const { return x0 + width; }  // one past the last column
  int y1() const { return y0 + height; } // one past the last row
  bool contains(int x, int y) const { return x >= x0 && x < x1() && y >= y0 && y < y1(); }
  bool empty() const { return width <= 0 || height <= 0; }
  std::size_t pixels() const { return empty() ? 0 : std::size_t(width) * std::size_t(height); }
  // Intersection of two windows (empty if they do not overlap).
  Window intersect(const Window& o) const;
  bool operator==(const Window&) const = default;
};

template <class T>
class Image {
 public:
  using value_type = T;
  Image() = default;
  Image(int width, int height, T fill = T{}, int origin_x = 0, int origin_y = 0)
      : w_(width), h_(height), ox_(origin_x), oy_(origin_y) {
    if (width < 0 || height < 0) throw std::invalid_argument("image: negative size");
    if (width > kMaxCoordinatePx || height > kMaxCoordinatePx || origin_x < -kMaxCoordinatePx ||
        origin_x > kMaxCoordinatePx || origin_y < -kMaxCoordinatePx || origin_y > kMaxCoordinatePx)
      throw std::invalid_argument("image: origin and size must lie within +-2^30 px");
    px_.assign(std::size_t(width) * std::size_t(height), fill);
  }
  explicit Image(const Window& w, T fill = T{}) : Image(w.width, w.height, fill, w.x0, w.y0) {}

  int width() const { return w_; }
  int height() const { return h_; }
  int origin_x() const { return ox_; }
  int origin_y() const { return oy_; }
  Window window() const { return {ox_, oy_, w_, h_}; }
  std::size_t size() const { return px_.size(); }
  bool empty() const { return px_.empty(); }

  // Local (window) coordinates: 0 <= x < width(), 0 <= y < height().
  T& operator()(int x, int y) { return px_[std::size_t(y) * std::size_t(w_) + std::size_t(x)]; }
  const T& operator()(int x, int y) const { return px_[std::size_t(y) * std::size_t(w_) + std::size_t(x)]; }
  T* row(int y) { return px_.data() + std::size_t(y) * std::size_t(w_); }
  const T* row(int y) const { return px_.data() + std::size_t(y) * std::size_t(w_); }
  T* data() { return px_.data(); }
  const T* data() const { return px_.data(); }
  std::span<T> pixels() { return px_; }
  std::span<const T> pixels() const { return px_; }

  void fill(T v) { std::fill(px_.begin(), px_.end(), v); }
  void set_origin(int x, int y) { ox_ = x; oy_ = y; }

 private:
  int w_ = 0, h_ = 0, ox_ = 0, oy_ = 0;
  std::vector<T> px_;
};

using ImageF = Image<float>;
using ImageD = Image<double>;
using ImageU16 = Image<std::uint16_t>;

// Copy with element conversion.
template <class To, class From>
Image<To> convert(const Image<From>& in) {
  Image<To> out(in.width(), in.height(), To{}, in.origin_x(), in.origin_y());
  for (std::size_t i = 0; i < in.size(); ++i) out.data()[i] = static_cast<To>(in.data()[i]);
  return out;
}

// Sub-image of `in` covering window `w` (full-frame coordinates); w must lie inside in.window().
template <class T>
Image<T> crop(const Image<T>& in, const Window& w) {
  const Window iw = in.window();
  if (w.intersect(iw) != w) throw std::out_of_range("crop: window outside image");
  Image<T> out(w);
  for (int y = 0; y < w.height; ++y) {
    const T* src = in.row(w.y0 - iw.y0 + y) + (w.x0 - iw.x0);
    std::copy(src, src + w.width, out.row(y));
  }
  return out;
}

}  // namespace starsim
