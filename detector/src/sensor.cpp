#include "starsim/detector/sensor.h"

#include "starsim/core/error.h"

namespace starsim::detector {

void SensorParams::validate() const {
  // 65536 keeps every full-frame coordinate and window end inside int.
  require(width_px >= 1 && width_px <= 65536, "width_px", "must be in 1..65536");
  require(height_px >= 1 && height_px <= 65536, "height_px", "must be in 1..65536");
}

}  // namespace starsim::detector
