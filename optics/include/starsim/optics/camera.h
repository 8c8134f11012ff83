#pragma once
// Camera: pinhole projection with radial distortion, field angles <-> pixels.
//
//   parameter        unit  default        meaning
//   focal_length_m   m     unset          focal length; needs pixel_pitch_m  } exactly one
//   fov_x_deg        deg   unset          full horizontal field of view      } of the two
//   pixel_pitch_m    m     unset          pixel pitch (required with focal_length_m)
//   principal_x_px   px    (W - 1) / 2    principal point column
//   principal_y_px   px    (H - 1) / 2    principal point row
//   k1               1     0              radial distortion on normalised coordinates
//   k2               1     0                r_d = r (1 + k1 r^2 + k2 r^4)
//   illumination     -     None           relative illumination of the focal plane: None, or
//                                         Cos4 = cos^4 H, the natural vignetting of a thin lens
//                                         (Slater's cos^4 law; Kingslake, Optical System Design, ch. 6),
//                                         or Table: illumination_table, linear in H
//   illumination_table deg, 1  -          (H, factor) pairs of a lens's measured or designed relative
//                                         illumination: H from 0 increasing, factors in (0, 1],
//                                         >= 2 pairs; beyond the last H its factor holds
//
// Field angles: a star at field angles (fx, fy) has direction
// (tan fx, tan fy, 1) in the camera frame (+z the boresight, +x along image
// columns, +y along image rows); a turntable rotated by fx about the y axis puts
// the star at field angle fx. Projection (pinhole: Hartley & Zisserman,
// Multiple View Geometry, 2nd ed., ch. 6; radial distortion: sec. 7.4):
//   (X, Y) = (tan fx, tan fy),  r^2 = X^2 + Y^2,  D = 1 + k1 r^2 + k2 r^4
//   x = cx + f D X,  y = cy + f D Y
// Focal length in px: f = focal_length_m / pixel_pitch_m, or f = (W/2) / tan(fov_x/2)
// (the FOV spans the W pixels edge to edge). Seed sensor: W = 2048, fov 18 deg
// => f = 1024 / tan 9 deg = 6465.3 px, 31.90 arcsec/px on axis (31.64 arcsec/px
// is the FOV-average 18 deg / 2048 px).
// Field height H: angle between the star and the boresight, atan(sqrt(X^2 + Y^2)).
//
// The frame size (W x H pixels) is not a camera parameter: it belongs to the
// sensor (detector::SensorParams, the one place it is stored) and is passed
// to the camera when it is built, so the projection and the rendered frame
// can never disagree.
#include <optional>
#include <utility>
#include <vector>

namespace starsim::optics {

// Frame size in pixels, as the sensor defines it (detector::SensorParams::size()).
struct FrameSize {
  int width_px = 2048;
  int height_px = 2048;
};

struct CameraParams {
  std::optional<double> focal_length_m;
  std::optional<double> fov_x_deg;
  std::optional<double> pixel_pitch_m;
  std::optional<double> principal_x_px;
  std::optional<double> principal_y_px;
  double k1 = 0.0;
  double k2 = 0.0;
  enum class Illumination { None, Cos4, Table };
  Illumination illumination = Illumination::None;
  std::vector<std::pair<double, double>> illumination_table;  // (field height deg, factor), Table only

  // The seed's camera: 18 deg FOV across its 2048 x 2048 px sensor, no distortion.
  static CameraParams seed_sensor() {
    CameraParams p;
    p.fov_x_deg = 18.0;
    return p;
  }
  // Focal length in pixels on a frame `frame` wide (after validate()).
  double focal_length_px(const FrameSize& frame) const;
  // Throws ParamError(field name, reason); "width_px"/"height_px" for a frame
  // smaller than 1 px; "k1" when the distortion folds over (r_d(r) not
  // increasing) before the corners of `frame` are reached.
  void validate(const FrameSize& frame) const;
};

struct PixelPosition {
  double x_px = 0.0;
  double y_px = 0.0;
};

struct FieldAngles {
  double x_deg = 0.0;
  double y_deg = 0.0;
};

// Local plate scale at a field point: angle on the sky per pixel of image
// displacement along the radial direction (away from the boresight) and across it.
struct PlateScale {
  double radial_arcsec_per_px = 0.0;
  double tangential_arcsec_per_px = 0.0;
};

// Field height H (deg) and azimuth (rad, in the image: atan2(tan fy, tan fx)) of a field direction.
double field_height_deg(double field_x_deg, double field_y_deg);
double field_azimuth_rad(double field_x_deg, double field_y_deg);

class Camera {
 public:
  Camera(const CameraParams& p, const FrameSize& frame);

  const CameraParams& params() const { return p_; }
  const FrameSize& frame() const { return frame_; }
  double focal_length_px() const { return f_; }
  double principal_x_px() const { return cx_; }
  double principal_y_px() const { return cy_; }

  // Field angles (|angle| < 90 deg) -> pixel position (may lie outside the frame).
  PixelPosition project(double field_x_deg, double field_y_deg) const;
  // Inverse of project() (Newton iteration on r (1 + k1 r^2 + k2 r^4) = r_d).
  FieldAngles field_angles(double x_px, double y_px) const;
  // Field height of the pixel position's direction (deg).
  double field_height_deg_at(double x_px, double y_px) const;
  // Local plate scale at a field point:
  //   radial      = 1 / (f (1 + 3 k1 t^2 + 5 k2 t^4)(1 + t^2))   rad/px,  t = tan H
  //   tangential  = cos H / (f (1 + k1 t^2 + k2 t^4))              rad/px
  PlateScale plate_scale(double field_x_deg, double field_y_deg) const;
  // The factor on a star's flux at a field point: 1 (None), or
  //   cos^4 H = 1 / (1 + tan^2 fx + tan^2 fy)^2   (Cos4), or
  //   the table interpolated linearly in H         (Table).
  double relative_illumination(double field_x_deg, double field_y_deg) const;

 private:
  CameraParams p_;
  FrameSize frame_;
  double f_ = 0, cx_ = 0, cy_ = 0;
};

}  // namespace starsim::optics
