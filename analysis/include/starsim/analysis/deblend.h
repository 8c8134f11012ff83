#pragma once
// Deblending: splitting one detected blob into the stars it holds, by
// SExtractor's multi-threshold method (Bertin & Arnouts 1996, A&AS 117, 393,
// sec. 3.3; as SEP's deblend.c does it).
//
//   parameter   unit  default  meaning
//   nthresh     1     32       levels, exponentially spaced between the detection
//                              threshold t0 and the blob's peak p: t_i = t0 (p/t0)^(i/nthresh)
//   min_cont    1     0.005    a branch is a separate source if its detect values above
//                              its level sum to more than min_cont of the blob's detect
//                              values, and another branch at the same split also does
//                              (SExtractor's DEBLEND_MINCONT; 1 = never split)
//   min_area_px px    3        branches smaller than this are not sources (SExtractor
//                              uses min(DETECT_MINAREA, 3))
//
// The blob is a tree of its connected parts at rising levels. Walking up,
// where a part splits into two or more parts that pass min_cont and min_area,
// each becomes a source (and is split further, recursively). Pixels of the
// blob outside every source's kernel (below the level where it split off) go
// to the source that makes them most probable: flux_k N(x; mean_k, cov_k), the
// bivariate Gaussian of the kernel's first and second moments (B&A 1996,
// sec. 3.3; the covariance gets 1/12 px^2 on its diagonal so that a kernel of
// one or two pixels stays regular).
#include <cstddef>
#include <span>
#include <vector>

namespace starsim::analysis {

struct DeblendParams {
  int nthresh = 32;
  double min_cont = 0.005;
  int min_area_px = 3;
  // Throws ParamError("nthresh" | "min_cont" | "min_area_px", reason):
  // nthresh in 1..1024 (1 = no deblending), min_cont in [0, 1], min_area_px >= 1.
  void validate() const;
};

// One pixel of a blob: position (any integer frame), flux above the local
// background (what the Gaussians that assign the pixels below the splits are
// weighted by), and detection value in the units of the threshold (e.g. the
// filtered f - level, over the rms), which the levels and min_cont apply to.
struct BlobPixel {
  int x = 0, y = 0;
  double flux = 0.0;
  double detect = 0.0;
};

struct DeblendResult {
  int sources = 1;          // >= 1
  std::vector<int> owner;   // per pixel: its source, 0 .. sources - 1
  int split_level = 0;      // lowest level index at which the blob split (0: not split)
};

// `threshold` is t0, the detection threshold in the units of `detect` (> 0).
// Sources are numbered in the order of their brightest pixel (detect value),
// brightest first; deterministic. A blob with fewer than 2 min_area kernels
// is one source.
DeblendResult deblend(std::span<const BlobPixel> pixels, double threshold, const DeblendParams& p = {});

}  // namespace starsim::analysis
