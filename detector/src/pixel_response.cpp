#include "starsim/detector/pixel_response.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "starsim/core/error.h"
#include "starsim/core/rng.h"
#include "starsim/detector/counter_batch.h"
#include "starsim/detector/sampling.h"

namespace starsim::detector {
namespace {

constexpr std::array<std::pair<FillPlacement, std::string_view>, 5> kPlacements{{
    {FillPlacement::Offset, "offset"},
    {FillPlacement::InsensitiveLeft, "insensitive_left"},
    {FillPlacement::InsensitiveRight, "insensitive_right"},
    {FillPlacement::InsensitiveBottom, "insensitive_bottom"},
    {FillPlacement::InsensitiveTop, "insensitive_top"},
}};

// Tolerance for "inside the pixel": rounding in offset +- fill/2 only.
constexpr double kEdgeTol = 1e-12;

}  // namespace

FillPlacement parse_fill_placement(std::string_view name) {
  for (const auto& [p, n] : kPlacements)
    if (n == name) return p;
  throw ParamError("placement", "unknown placement '" + std::string(name) +
                                    "' (offset, insensitive_left, insensitive_right, "
                                    "insensitive_bottom, insensitive_top)");
}

std::string_view to_string(FillPlacement p) {
  for (const auto& [q, n] : kPlacements)
    if (q == p) return n;
  return "offset";
}

void PixelResponseParams::validate() const {
  require(fill_x > 0.0 && fill_x <= 1.0, "fill_x", "must be in (0, 1]");
  require(fill_y > 0.0 && fill_y <= 1.0, "fill_y", "must be in (0, 1]");
  require(std::isfinite(offset_x_px), "offset_x_px", "must be finite");
  require(std::isfinite(offset_y_px), "offset_y_px", "must be finite");
  const bool names_x = placement == FillPlacement::InsensitiveLeft || placement == FillPlacement::InsensitiveRight;
  const bool names_y = placement == FillPlacement::InsensitiveBottom || placement == FillPlacement::InsensitiveTop;
  require(!names_x || offset_x_px == 0.0, "offset_x_px",
          "must be 0 with placement " + std::string(to_string(placement)));
  require(!names_y || offset_y_px == 0.0, "offset_y_px",
          "must be 0 with placement " + std::string(to_string(placement)));
  require(std::abs(offset_x_px) + 0.5 * fill_x <= 0.5 + kEdgeTol, "offset_x_px",
          "sensitive rectangle must stay inside the pixel (|offset_x_px| + fill_x/2 <= 0.5)");
  require(std::abs(offset_y_px) + 0.5 * fill_y <= 0.5 + kEdgeTol, "offset_y_px",
          "sensitive rectangle must stay inside the pixel (|offset_y_px| + fill_y/2 <= 0.5)");
  require(prnu_rms >= 0.0 && prnu_rms <= 1.0, "prnu_rms", "must be in [0, 1]");
}

optics::PixelAperture PixelResponseParams::aperture() const {
  double cx = offset_x_px, cy = offset_y_px;
  switch (placement) {
    case FillPlacement::Offset: break;
    case FillPlacement::InsensitiveLeft: cx = 0.5 * (1.0 - fill_x); break;
    case FillPlacement::InsensitiveRight: cx = -0.5 * (1.0 - fill_x); break;
    case FillPlacement::InsensitiveBottom: cy = 0.5 * (1.0 - fill_y); break;
    case FillPlacement::InsensitiveTop: cy = -0.5 * (1.0 - fill_y); break;
  }
  optics::PixelAperture a;
  a.x_lo = std::max(-0.5, cx - 0.5 * fill_x);
  a.x_hi = std::min(0.5, cx + 0.5 * fill_x);
  a.y_lo = std::max(-0.5, cy - 0.5 * fill_y);
  a.y_hi = std::min(0.5, cy + 0.5 * fill_y);
  return a;
}

namespace {
float gain_from(double prnu_rms, double z) { return float(std::max(0.0, 1.0 + prnu_rms * z)); }
}  // namespace

float PixelResponseParams::prnu_gain(std::uint64_t seed, std::uint64_t pixel) const {
  if (prnu_rms == 0.0) return 1.0f;
  const auto b = CounterRng(seed, Stream::Prnu, 0, pixel).next();
  LazyCounterRng more(seed, Stream::Prnu, 0, pixel, 1);  // after block 0
  return gain_from(prnu_rms, StandardNormal()(b[0], more));
}

void PixelResponseParams::prnu_gains(std::uint64_t seed, std::uint64_t item0, int n, float* gain) const {
  if (prnu_rms == 0.0) {
    std::fill(gain, gain + n, 1.0f);
    return;
  }
  CounterBlocks b;
  counter_blocks(seed, Stream::Prnu, 0, item0, n, b);
  const StandardNormal normal;
  double z[CounterBlocks::kMax];
  for (std::uint64_t slow = normal.fast_batch(b.w[0], n, z); slow; slow &= slow - 1) {
    const int i = __builtin_ctzll(slow);
    LazyCounterRng more(seed, Stream::Prnu, 0, item0 + std::uint64_t(i), 1);
    z[i] = normal(b.w[0][i], more);
  }
  for (int i = 0; i < n; ++i) gain[i] = gain_from(prnu_rms, z[i]);
}

}  // namespace starsim::detector
