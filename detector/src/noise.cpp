#include "starsim/detector/noise.h"

#include <cmath>

#include "starsim/core/error.h"

namespace starsim::detector {

void NoiseParams::validate() const {
  require(std::isfinite(background_e_per_px_s) && background_e_per_px_s >= 0.0,
          "background_e_per_px_s", "must be finite and >= 0");
  require(std::isfinite(read_noise_e) && read_noise_e >= 0.0, "read_noise_e",
          "must be finite and >= 0");
}

}  // namespace starsim::detector
