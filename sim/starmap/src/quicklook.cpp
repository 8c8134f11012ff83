#include "starsim/starmap/quicklook.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace starsim::starmap {

namespace {

// Median of a strided subsample (at most ~1e6 values).
double median_of(std::vector<float> v) {
  if (v.empty()) return 0.0;
  auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

ImageF quicklook(const ImageF& dn, const std::vector<Mark>& marks, const QuicklookParams& p) {
  ImageF out(dn.window(), 0.0f);
  const std::size_t n = dn.size();
  if (n == 0) return out;
  const std::size_t stride = std::max<std::size_t>(1, n / 1000000);
  std::vector<float> sample;
  sample.reserve(n / stride + 1);
  for (std::size_t i = 0; i < n; i += stride) sample.push_back(dn.data()[i]);
  const double med = median_of(sample);
  for (auto& s : sample) s = std::fabs(s - float(med));
  const double sigma = std::max(1.4826 * median_of(sample), 0.5);  // at least the quantisation noise of 1 DN
  const double black = med + p.black_sigma * sigma, soft = p.softening_sigma * sigma;
  const double white = std::max(double(*std::max_element(dn.data(), dn.data() + n)), black + soft);
  const double norm = 255.0 / std::asinh((white - black) / soft);
  for (std::size_t i = 0; i < n; ++i) {
    const double q = norm * std::asinh((dn.data()[i] - black) / soft);
    out.data()[i] = float(std::clamp(std::round(q), 0.0, 255.0));
  }
  // Rings: every pixel whose centre is within half a pixel of the circle.
  const double r = p.marker_radius_px;
  for (const auto& m : marks) {
    const int x0 = int(std::floor(m.x_px - r - 1)), x1 = int(std::ceil(m.x_px + r + 1));
    const int y0 = int(std::floor(m.y_px - r - 1)), y1 = int(std::ceil(m.y_px + r + 1));
    for (int y = std::max(y0, dn.origin_y()); y <= std::min(y1, dn.origin_y() + dn.height() - 1); ++y)
      for (int x = std::max(x0, dn.origin_x()); x <= std::min(x1, dn.origin_x() + dn.width() - 1); ++x)
        if (std::fabs(std::hypot(x - m.x_px, y - m.y_px) - r) <= 0.5) {
          float& v = out.row(y - dn.origin_y())[x - dn.origin_x()];
          v = std::max(v, 160.0f);
        }
  }
  return out;
}

std::string ds9_regions(const std::vector<Mark>& marks, double radius_px) {
  std::string s = "# Region file format: DS9 version 4.1\n# starsim truth stars; image coordinates (FITS pixel = x + 1)\n";
  s += "global color=green width=1 font=\"helvetica 10 normal roman\"\nimage\n";
  char buf[256];
  for (const auto& m : marks) {
    std::snprintf(buf, sizeof buf, "circle(%.4f,%.4f,%.2f) # text={%s}\n", m.x_px + 1, m.y_px + 1, radius_px,
                  m.label.c_str());
    s += buf;
  }
  return s;
}

}  // namespace starsim::starmap
