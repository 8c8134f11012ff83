// Camera (parameter table and equations in camera.h).
#include "starsim/optics/camera.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "starsim/core/error.h"

namespace starsim::optics {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kArcsecPerRad = 180.0 * 3600.0 / std::numbers::pi;

double distort(double r, double k1, double k2) {  // r_d = r (1 + k1 r^2 + k2 r^4)
  const double r2 = r * r;
  return r * (1.0 + k1 * r2 + k2 * r2 * r2);
}
double distort_slope(double r, double k1, double k2) {  // d r_d / d r
  const double r2 = r * r;
  return 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2;
}

void check_field_angle(double a, const char* key) {
  require(std::isfinite(a) && std::abs(a) < 90.0, key, "field angle must be within (-90, 90) deg");
}

}  // namespace

double field_height_deg(double fx, double fy) {
  return std::atan(std::hypot(std::tan(fx * kDeg), std::tan(fy * kDeg))) / kDeg;
}

double field_azimuth_rad(double fx, double fy) { return std::atan2(std::tan(fy * kDeg), std::tan(fx * kDeg)); }

double CameraParams::focal_length_px(const FrameSize& frame) const {
  if (focal_length_m) return *focal_length_m / pixel_pitch_m.value_or(1.0);
  return 0.5 * frame.width_px / std::tan(0.5 * fov_x_deg.value_or(0.0) * kDeg);
}

void CameraParams::validate(const FrameSize& frame) const {
  const int width_px = frame.width_px, height_px = frame.height_px;
  require(width_px > 0, "width_px", "must be positive");
  require(height_px > 0, "height_px", "must be positive");
  require(focal_length_m.has_value() != fov_x_deg.has_value(), focal_length_m ? "fov_x_deg" : "focal_length_m",
          "give exactly one of focal_length_m (with pixel_pitch_m) and fov_x_deg");
  if (focal_length_m) {
    require(std::isfinite(*focal_length_m) && *focal_length_m > 0, "focal_length_m", "must be positive");
    require(pixel_pitch_m.has_value(), "pixel_pitch_m", "is required with focal_length_m");
  } else {
    require(std::isfinite(*fov_x_deg) && *fov_x_deg > 0 && *fov_x_deg < 180, "fov_x_deg",
            "must be in (0, 180) deg");
  }
  if (pixel_pitch_m)
    require(std::isfinite(*pixel_pitch_m) && *pixel_pitch_m > 0, "pixel_pitch_m", "must be positive");
  if (principal_x_px) require(std::isfinite(*principal_x_px), "principal_x_px", "must be finite");
  if (principal_y_px) require(std::isfinite(*principal_y_px), "principal_y_px", "must be finite");
  if (illumination == Illumination::Table) {
    const auto& t = illumination_table;
    require(t.size() >= 2, "illumination_table", "give at least 2 (field height deg, factor) pairs");
    require(t[0].first == 0.0, "illumination_table", "the first field height must be 0 deg");
    for (std::size_t i = 0; i < t.size(); ++i) {
      require(std::isfinite(t[i].second) && t[i].second > 0.0 && t[i].second <= 1.0, "illumination_table",
              "factors must be in (0, 1], got " + std::to_string(t[i].second) + " at pair " + std::to_string(i + 1));
      require(std::isfinite(t[i].first) && t[i].first < 90.0, "illumination_table",
              "field heights must be below 90 deg");
      if (i > 0)
        require(t[i].first > t[i - 1].first, "illumination_table",
                "field heights must increase (pair " + std::to_string(i + 1) + ")");
    }
  }
  require(std::isfinite(k1), "k1", "must be finite");
  require(std::isfinite(k2), "k2", "must be finite");
  // The distortion must be invertible out to the farthest frame corner.
  const double f = focal_length_px(frame);
  const double cx = principal_x_px.value_or(0.5 * (width_px - 1));
  const double cy = principal_y_px.value_or(0.5 * (height_px - 1));
  const double dx = std::max(std::abs(-0.5 - cx), std::abs(width_px - 0.5 - cx));
  const double dy = std::max(std::abs(-0.5 - cy), std::abs(height_px - 0.5 - cy));
  const double rd_corner = std::hypot(dx, dy) / f;
  const double step = rd_corner / 4096.0;
  for (double r = 0.0; distort(r, k1, k2) < rd_corner; r += step)
    require(distort_slope(r, k1, k2) > 0 && r < 1e3 * rd_corner + 1.0, "k1",
            "radial distortion (k1, k2) folds over inside the frame: r (1 + k1 r^2 + k2 r^4) must "
            "increase out to the frame corners");
}

Camera::Camera(const CameraParams& p, const FrameSize& frame) : p_(p), frame_(frame) {
  p_.validate(frame_);
  f_ = p_.focal_length_px(frame_);
  cx_ = p_.principal_x_px.value_or(0.5 * (frame_.width_px - 1));
  cy_ = p_.principal_y_px.value_or(0.5 * (frame_.height_px - 1));
}

PixelPosition Camera::project(double fx_deg, double fy_deg) const {
  check_field_angle(fx_deg, "field_x_deg");
  check_field_angle(fy_deg, "field_y_deg");
  const double X = std::tan(fx_deg * kDeg), Y = std::tan(fy_deg * kDeg);
  const double r2 = X * X + Y * Y;
  const double d = 1.0 + p_.k1 * r2 + p_.k2 * r2 * r2;
  return {cx_ + f_ * d * X, cy_ + f_ * d * Y};
}

FieldAngles Camera::field_angles(double x_px, double y_px) const {
  const double xd = (x_px - cx_) / f_, yd = (y_px - cy_) / f_;
  const double rd = std::hypot(xd, yd);
  double scale = 1.0;  // r / r_d
  if (rd > 0 && (p_.k1 != 0 || p_.k2 != 0)) {
    double r = rd;
    for (int it = 0; it < 100; ++it) {  // Newton on r (1 + k1 r^2 + k2 r^4) - r_d = 0
      const double dr = (distort(r, p_.k1, p_.k2) - rd) / distort_slope(r, p_.k1, p_.k2);
      r -= dr;
      if (std::abs(dr) <= 1e-15 * (1.0 + r)) break;
    }
    scale = r / rd;
  }
  return {std::atan(xd * scale) / kDeg, std::atan(yd * scale) / kDeg};
}

double Camera::field_height_deg_at(double x_px, double y_px) const {
  const FieldAngles a = field_angles(x_px, y_px);
  return field_height_deg(a.x_deg, a.y_deg);
}

double Camera::relative_illumination(double field_x_deg, double field_y_deg) const {
  if (p_.illumination == CameraParams::Illumination::None) return 1.0;
  if (p_.illumination == CameraParams::Illumination::Table) {
    const auto& t = p_.illumination_table;
    const double H = field_height_deg(field_x_deg, field_y_deg);
    if (H >= t.back().first) return t.back().second;
    const auto hi = std::upper_bound(t.begin(), t.end(), H, [](double h, const auto& e) { return h < e.first; });
    const auto lo = hi - 1;
    return lo->second + (hi->second - lo->second) * (H - lo->first) / (hi->first - lo->first);
  }
  const double X = std::tan(field_x_deg * kDeg), Y = std::tan(field_y_deg * kDeg);
  const double q = 1.0 + X * X + Y * Y;  // 1 / cos^2 H
  return 1.0 / (q * q);
}

PlateScale Camera::plate_scale(double fx_deg, double fy_deg) const {
  check_field_angle(fx_deg, "field_x_deg");
  check_field_angle(fy_deg, "field_y_deg");
  const double H = field_height_deg(fx_deg, fy_deg) * kDeg, t = std::tan(H), t2 = t * t;
  const double radial = 1.0 / (f_ * distort_slope(t, p_.k1, p_.k2) * (1.0 + t2));
  const double tangential = std::cos(H) / (f_ * (1.0 + p_.k1 * t2 + p_.k2 * t2 * t2));
  return {radial * kArcsecPerRad, tangential * kArcsecPerRad};
}

}  // namespace starsim::optics
