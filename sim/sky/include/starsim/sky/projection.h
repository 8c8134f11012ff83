#pragma once
// A catalogue seen by a camera at an attitude: each star's direction in the
// camera frame (attitude.h), its field angles and its pixel position through
// the camera model (optics/camera.h, distortion included).
//
// Selection: stars in front of the camera within `margin_px` of the frame
// (their PSF tails reach into it); in_frame marks those whose position lies on
// the frame, [-0.5, W - 0.5) x [-0.5, H - 0.5). A cone test on the field
// height (the frame's corner plus the margin) skips the rest of the sky
// before any projection, so a 1e5-star sky costs one dot product per star.
#include <cstdint>
#include <vector>

#include "starsim/optics/camera.h"
#include "starsim/sky/apparent.h"
#include "starsim/sky/attitude.h"
#include "starsim/sky/catalogue.h"

namespace starsim::sky {

struct ProjectedStar {
  CatalogueStar star;
  Vec3 direction{0, 0, 1};  // apparent direction (ICRS axes) that was projected
  double field_x_deg = 0, field_y_deg = 0;
  double x_px = 0, y_px = 0;
  bool in_frame = false;
};

// In catalogue order. Each star is seen at `epoch_jd` by an observer moving
// at `observer_v_km_s` (apparent.h: proper motion, then aberration).
std::vector<ProjectedStar> project_catalogue(const Catalogue& c, const Attitude& a, const optics::Camera& cam,
                                             double margin_px = 16.0, double epoch_jd = kJ2000Jd,
                                             const Vec3& observer_v_km_s = {0, 0, 0});

}  // namespace starsim::sky
