#pragma once
// Sensor geometry: the FULL frame, the one place a scene stores its frame
// size (the camera's projection gets it from here: size()). Random numbers of pixel (x, y) are keyed by
// the full-frame index y * width_px + x, so a window exposure equals the
// full-frame exposure at the same pixels.
//
// | key       | unit  | default | meaning                    |
// |-----------|-------|---------|----------------------------|
// | width_px  | pixel | 2048    | columns (the seed's sensor) |
// | height_px | pixel | 2048    | rows                       |
#include <cstdint>

#include "starsim/core/image.h"
#include "starsim/optics/camera.h"

namespace starsim::detector {

struct SensorParams {
  int width_px = 2048;   // 1 .. 65536
  int height_px = 2048;  // 1 .. 65536
  void validate() const;  // throws ParamError(key, reason)

  Window frame() const { return {0, 0, width_px, height_px}; }
  optics::FrameSize size() const { return {width_px, height_px}; }
  std::uint64_t pixel_index(int x, int y) const {
    return std::uint64_t(y) * std::uint64_t(width_px) + std::uint64_t(x);
  }
};

}  // namespace starsim::detector
