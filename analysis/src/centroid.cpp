#include "starsim/analysis/centroid.h"

#include <cmath>

#include "starsim/core/error.h"

namespace starsim::analysis {

void NoiseModel::validate() const {
  require(std::isfinite(gain_e_per_dn) && gain_e_per_dn > 0.0, "gain_e_per_dn",
          "must be > 0 (electrons per DN)");
  require(std::isfinite(offset_dn), "offset_dn", "must be finite");
  require(std::isfinite(read_noise_dn) && read_noise_dn >= 0.0, "read_noise_dn", "must be >= 0");
  require(std::isfinite(quantization_dn2) && quantization_dn2 >= 0.0, "quantization_dn2",
          "must be >= 0");
  require(read_noise_dn * read_noise_dn + quantization_dn2 > 0.0, "read_noise_dn",
          "read_noise_dn^2 + quantization_dn2 must be > 0 (a dark pixel needs a variance)");
  require(!std::isnan(saturation_dn), "saturation_dn", "must not be NaN");
}

std::string describe_centroid_flags(std::uint32_t flags) {
  static const struct { std::uint32_t bit; const char* text; } names[] = {
      {kCentroidEmptyRoi, "empty ROI"},
      {kCentroidRoiOutside, "ROI outside the image"},
      {kCentroidNoSignal, "no pixel above threshold (weights sum <= 0)"},
      {kCentroidFitFailed, "fit failed"},
      {kCentroidLeftRoi, "position left the ROI"},
      {kCentroidRoiClipped, "ROI clipped to the image"},
      {kCentroidSaturated, "saturated pixel in ROI"},
      {kCentroidNotConverged, "iteration limit reached"},
  };
  if (flags == 0) return "ok";
  std::string s;
  for (const auto& n : names) {
    if (flags & n.bit) {
      if (!s.empty()) s += ", ";
      s += n.text;
    }
  }
  return s;
}

Window square_window(int px, int py, int half_width_px) {
  const int hw = half_width_px < 0 ? 0 : half_width_px;
  if (hw > kMaxCoordinatePx / 4 || px < -kMaxCoordinatePx / 2 || px > kMaxCoordinatePx / 2 ||
      py < -kMaxCoordinatePx / 2 || py > kMaxCoordinatePx / 2)
    throw std::invalid_argument("square_window: the centre must lie within +-2^29 px and the half width within 2^28 px");
  return {px - hw, py - hw, 2 * hw + 1, 2 * hw + 1};
}

}  // namespace starsim::analysis
