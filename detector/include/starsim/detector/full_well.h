#pragma once
// Full-well capacity and blooming.
//
// | key         | unit | default  | meaning                                      |
// |-------------|------|----------|----------------------------------------------|
// | full_well_e | e-   | infinity | charge capacity of a pixel, > 0              |
// | blooming    | bool | false    | spill charge above full well along the column |
//
// Without blooming the charge is clipped at full_well_e. With blooming the
// excess of a pixel is split in two halves that flow up and down its column,
// each filling the nearest pixels that still have room; charge that reaches
// the edge of the image is lost (the frame edge for full-frame exposures, the
// window edge for window exposures: a window equals the full frame only if no
// trail crosses its edge). Charge is conserved otherwise.
#include <cstddef>
#include <limits>

namespace starsim::detector {

struct FullWellParams {
  double full_well_e = std::numeric_limits<double>::infinity();  // no clipping
  bool blooming = false;
  void validate() const;  // throws ParamError(key, reason)
};

// Blooming of `height` values spaced `stride` apart (one column of an image):
// afterwards every value is <= full_well. With integer_split the excess is
// split as floor(E/2) up and the rest down (electron counts stay integers);
// otherwise E/2 each way. Linear time (the walk skips full pixels with
// path-halving links). `work` must hold 2 * (height + 2) ints.
void bloom_column(double* column, std::ptrdiff_t stride, int height, double full_well,
                  bool integer_split, int* work);

}  // namespace starsim::detector
