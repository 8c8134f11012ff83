#include "starsim/starmap/smear.h"

#include <algorithm>
#include <cmath>

namespace starsim::starmap {

sky::Attitude attitude_at(const sky::Attitude& a0, const sky::Vec3& w, double t) {
  if (t == 0 || (w[0] == 0 && w[1] == 0 && w[2] == 0)) return a0;
  return a0.rotated({w[0] * t, w[1] * t, w[2] * t});
}

bool position_at(const sky::Vec3& v, const sky::Attitude& a0, const sky::Vec3& w, double t,
                 const optics::Camera& cam, optics::PixelPosition& out) {
  double fx = 0, fy = 0;
  if (!sky::camera_to_field(attitude_at(a0, w, t).to_camera(v), fx, fy)) return false;
  if (std::fabs(fx) >= 89.0 || std::fabs(fy) >= 89.0) return false;
  out = cam.project(fx, fy);
  return true;
}

std::vector<render::TrackSample> smear_track(const sky::Vec3& v, const sky::Attitude& a0, const sky::Vec3& w,
                                             double t0, double t1, const optics::Camera& cam, double step_px) {
  if (w[0] == 0 && w[1] == 0 && w[2] == 0) return {};
  // Track length: a polygon of 64 chords.
  constexpr int kChords = 64;
  double length = 0;
  optics::PixelPosition prev;
  if (!position_at(v, a0, w, t0, cam, prev)) return {};
  for (int i = 1; i <= kChords; ++i) {
    optics::PixelPosition p;
    if (!position_at(v, a0, w, t0 + (t1 - t0) * i / kChords, cam, p)) return {};
    length += std::hypot(p.x_px - prev.x_px, p.y_px - prev.y_px);
    prev = p;
  }
  const int n = int(std::clamp(std::ceil(length / step_px), 1.0, 1e6));
  static const double node[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};  // sqrt(3/5)
  static const double weight[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};            // /2: on [0, 1]
  std::vector<render::TrackSample> out;
  out.reserve(std::size_t(3 * n));
  const double h = (t1 - t0) / n;
  for (int s = 0; s < n; ++s)
    for (int k = 0; k < 3; ++k) {
      optics::PixelPosition p;
      if (!position_at(v, a0, w, t0 + h * (s + 0.5 + 0.5 * node[k]), cam, p)) return {};
      out.push_back({p.x_px, p.y_px, weight[k] / n});
    }
  return out;
}

}  // namespace starsim::starmap
