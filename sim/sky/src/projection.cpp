// A catalogue projected through the camera (projection.h).
#include "starsim/sky/projection.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace starsim::sky {

std::vector<ProjectedStar> project_catalogue(const Catalogue& c, const Attitude& a, const optics::Camera& cam,
                                             double margin_px, double epoch_jd, const Vec3& observer_v_km_s) {
  const auto& f = cam.frame();
  const double W = f.width_px, H = f.height_px;
  // The widest field height the frame (plus margin) reaches: its four corners.
  double h_max = 0;
  for (double x : {-0.5 - margin_px, W - 0.5 + margin_px})
    for (double y : {-0.5 - margin_px, H - 0.5 + margin_px}) h_max = std::max(h_max, cam.field_height_deg_at(x, y));
  // Half a degree of slack covers aberration (< 21 arcsec), applied after the test.
  const double cos_cone = std::cos(std::min(89.0, h_max + 0.5) * std::numbers::pi / 180.0);
  const Vec3& z = a.matrix()[2];
  std::vector<ProjectedStar> out;
  for (const auto& s : c.stars) {
    const Vec3 v0 = direction_at(s, epoch_jd);  // proper motion
    if (z[0] * v0[0] + z[1] * v0[1] + z[2] * v0[2] < cos_cone) continue;
    const Vec3 v = aberrate(v0, observer_v_km_s);
    ProjectedStar p;
    p.star = s;
    p.direction = v;
    if (!camera_to_field(a.to_camera(v), p.field_x_deg, p.field_y_deg)) continue;
    const optics::PixelPosition px = cam.project(p.field_x_deg, p.field_y_deg);
    if (!(px.x_px >= -0.5 - margin_px && px.x_px < W - 0.5 + margin_px && px.y_px >= -0.5 - margin_px &&
          px.y_px < H - 0.5 + margin_px))
      continue;
    p.x_px = px.x_px;
    p.y_px = px.y_px;
    p.in_frame = px.x_px >= -0.5 && px.x_px < W - 0.5 && px.y_px >= -0.5 && px.y_px < H - 0.5;
    out.push_back(p);
  }
  return out;
}

}  // namespace starsim::sky
