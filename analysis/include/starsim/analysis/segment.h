#pragma once
// Star extraction: background estimation and segmentation of a frame (or a
// window of one) into connected blobs of pixels above a threshold.
//
// Background (BackgroundParams):
//   name            unit  default   meaning
//   estimator       -     median    level of the clipped sample: median, mean, or
//                                   mode = 2.5 median - 1.5 mean (SExtractor,
//                                   Bertin & Arnouts 1996; median if skewed)
//   clip_sigma      -     3         kappa of the iterative kappa-sigma clipping
//   border_px       px    0         0: whole image; > 0: only a border this wide
// Accuracy knobs:
//   max_iterations  -     10        clipping passes
//   max_samples     -     262144    above this many pixels, a regular grid subsample (0 = all)
// Clipping: keep the pixels within clip_sigma * scale of the centre, with
// centre = median and scale = standard deviation of the kept sample divided by
// its truncation factor (a clipped normal has a smaller std), repeated until
// the kept set no longer changes. Unbiased for Gaussian noise, and it also
// works on integer data, where a MAD would be quantised.
//
// Segmentation (SegmentParams):
//   name            unit  default   meaning
//   threshold_mode  -     sigma     "fixed": threshold_dn; "sigma": level + k_sigma * sigma
//   threshold_dn    DN    0         fixed threshold; a pixel is set if f >= threshold
//   k_sigma         -     5         threshold in background sigmas above the level
//   min_area_px     px    3         smaller blobs are rejected (hot pixels, noise)
//   max_area_px     px    0         larger blobs are rejected; 0 = no limit
//   saturation_dn   DN    +inf      f >= saturation_dn flags the blob saturated
// Connected components: 8-connectivity, two passes with union-find (segment.cpp).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "starsim/analysis/background_map.h"
#include "starsim/core/image.h"

namespace starsim::analysis {

enum class BackgroundEstimator { Median, Mean, Mode };
enum class ThresholdMode { Fixed, Sigma };

// "median" | "mean" | "mode"; throws ParamError("estimator", ...).
BackgroundEstimator parse_background_estimator(const std::string& s);
// "fixed" | "sigma"; throws ParamError("threshold_mode", ...).
ThresholdMode parse_threshold_mode(const std::string& s);

struct BackgroundParams {
  BackgroundEstimator estimator = BackgroundEstimator::Median;
  double clip_sigma = 3.0;
  int border_px = 0;
  int max_iterations = 10;
  std::size_t max_samples = std::size_t(1) << 18;
  void validate() const;  // clip_sigma >= 1, border_px >= 0, max_iterations >= 1
};

struct Background {
  double level_dn = 0.0;   // background level
  double sigma_dn = 0.0;   // background noise, 1 sigma
  std::size_t npix = 0;    // pixels kept after clipping
  int iterations = 0;      // clipping passes done
};

// Throws std::invalid_argument for an empty image (or one without a finite
// pixel), ParamError for invalid parameters. A border wider than half the
// image selects the whole image.
Background estimate_background(const ImageF& img, const BackgroundParams& p = {});

struct SegmentParams {
  ThresholdMode threshold_mode = ThresholdMode::Sigma;
  double threshold_dn = 0.0;
  double k_sigma = 5.0;
  int min_area_px = 3;
  int max_area_px = 0;
  double saturation_dn = std::numeric_limits<double>::infinity();
  BackgroundParams background;
  void validate() const;
};

enum BlobFlag : std::uint32_t {
  kBlobSaturated = 1u << 0,          // a pixel >= saturation_dn
  kBlobTouchesWindowEdge = 1u << 1,  // touches the border of the image given to segment()
  kBlobTouchesFrameEdge = 1u << 2,   // touches the border of the full frame
};

struct Blob {
  Window bbox;              // bounding box, full-frame coordinates
  int area = 0;             // pixels above threshold
  double peak_dn = 0.0;     // brightest pixel value
  int peak_x = 0, peak_y = 0;   // its full-frame position
  double flux_dn = 0.0;     // sum of (f - background level) over the blob
  double x = 0.0, y = 0.0;  // isophotal barycentre of (f - level), full-frame
  int n_saturated = 0;      // pixels >= saturation_dn
  std::uint32_t flags = 0;
};

struct Segmentation {
  Background background;    // estimated (also in fixed mode, for flux_dn)
  double threshold_dn = 0.0;   // threshold used
  std::vector<Blob> blobs;  // accepted blobs, brightest flux first
  int rejected_small = 0;   // blobs below min_area_px
  int rejected_large = 0;   // blobs above max_area_px
};

// Segments `img` (a frame or a window of one; positions are full-frame). `frame`
// is the full frame's extent for the frame-edge flag; empty = img.window().
// Throws std::invalid_argument for an empty image, ParamError for bad parameters.
Segmentation segment(const ImageF& img, const SegmentParams& p, const Window& frame = {});
// Same with a background already known (no estimation).
Segmentation segment(const ImageF& img, const SegmentParams& p, const Background& bg,
                     const Window& frame = {});
// Same on a background that varies (background_map.h): a pixel is set if
// f >= level(x, y) + k_sigma * rms(x, y) ("sigma"), or f - level(x, y) >=
// threshold_dn ("fixed": above the local level); flux and barycentre are
// measured from level(x, y). The Segmentation's background and threshold are
// the map's global values. std::invalid_argument unless the maps cover img's window.
Segmentation segment(const ImageF& img, const SegmentParams& p, const BackgroundMap& map,
                     const Window& frame = {});

// Centroiding ROI for a blob: the square of side 2*half_width_px + 1 centred on
// its peak pixel, or its bounding box when half_width_px <= 0.
Window centroid_window(const Blob& b, int half_width_px);

}  // namespace starsim::analysis
