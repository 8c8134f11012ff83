#pragma once
// Source extraction from a whole frame: background and noise maps on a mesh
// (background_map.h), a detection filter, thresholding, 8-connected blobs,
// multi-threshold deblending (deblend.h), then one centroider per source on a
// background-subtracted cutout in which the pixels of every other source
// are masked. Depends on the image only: it runs unchanged on camera frames.
// One pass over the rows filters, thresholds and keeps only the runs of
// detected pixels (with their level and rms), so no full-frame image is made
// besides the input (a copy when it holds NaN or infinite pixels).
//
// ExtractParams:
//   name            unit   default     meaning
//   background      -      {}          mesh (box_px 64, 3 x 3 filter, 3-sigma clipping)
//   threshold_mode  -      sigma       sigma: detect where filtered (f - level) >= k_sigma rms;
//                                      fixed: where filtered (f - level) >= threshold_dn
//   k_sigma         1      3           in units of the (unfiltered) background rms
//   threshold_dn    DN     0           fixed mode
//   filter_fwhm_px  px     2           Gaussian detection filter (sum 1, cut at 2 sigma); 0 = none
//                                      (SExtractor's FILTER: the threshold applies to the
//                                      filtered image, measurements to the unfiltered one)
//   min_area_px     px     5           smaller blobs are dropped (deblended branches: below
//                                      min(min_area_px, 3), as SExtractor)
//   max_area_px     px     0           larger blobs are dropped; 0 = no limit
//   deblend         -      {32, 0.005} nthresh, min_cont (deblend.min_area_px is set from min_area_px)
//   centroider      -      gauss_fit   any centroid_factory method; its background and
//                                      threshold are set per source (below)
//   roi_margin_px   px     2           centroid ROI: the source's bounding box grown by this
//   gain_e_per_dn   e-/DN  NaN         conversion gain; NaN = unknown: uncertainties then
//                                      hold the background noise only, not the stars' shot noise
//   saturation_dn   DN     +inf        f >= this flags the source saturated (> 0)
//
// Per source the centroider sees f - level(x, y) (so background_dn = 0), with
// threshold_dn = k_sigma rms (threshold_cog, cog, squared_cog; fixed mode:
// threshold_dn), and the noise model var = (f - level) / gain + rms^2 (rms at
// the source's peak; it already holds read, dark, sky and quantisation noise).
// Sources are ordered by isophotal flux, brightest first (ties: raster order
// of the peak); the result does not depend on the thread count.
#include <cstdint>
#include <limits>
#include <vector>

#include "starsim/analysis/background_map.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/analysis/deblend.h"
#include "starsim/analysis/segment.h"

namespace starsim::analysis {

// The default centroider: a Gaussian fit on the background-subtracted cutout
// (the background is known from the map, so it is not fitted).
inline GaussFitParams extract_default_centroider() {
  GaussFitParams g;
  g.fit_background = false;
  g.background_dn = 0.0;
  return g;
}

struct ExtractParams {
  BackgroundMapParams background;
  ThresholdMode threshold_mode = ThresholdMode::Sigma;
  double k_sigma = 3.0;
  double threshold_dn = 0.0;
  double filter_fwhm_px = 2.0;
  int min_area_px = 5;
  int max_area_px = 0;
  DeblendParams deblend;
  CentroiderParams centroider = extract_default_centroider();
  int roi_margin_px = 2;
  double gain_e_per_dn = std::numeric_limits<double>::quiet_NaN();
  double saturation_dn = std::numeric_limits<double>::infinity();
  // Throws ParamError naming the field (k_sigma, filter_fwhm_px, ..., or the
  // nested field's own name).
  void validate() const;
};

enum SourceFlag : std::uint32_t {
  kSourceSaturated = 1u << 0,       // a pixel >= saturation_dn
  kSourceFrameEdge = 1u << 1,       // its pixels touch the frame's border
  kSourceDeblended = 1u << 2,       // its blob held more than one source
  kSourceMaskedNeighbour = 1u << 3, // pixels of another source in its ROI were masked
  kSourceCentroidFailed = 1u << 4,  // the centroider returned an error (x, y: isophotal)
};
// "saturated, deblended", or "ok" for 0.
std::string describe_source_flags(std::uint32_t flags);

struct Source {
  int id = 0;                    // 0-based, in the output order
  double x = 0, y = 0;           // the centroider's position, full-frame px
  double sigma_x = 0, sigma_y = 0;   // its 1-sigma uncertainty, px
  double x_iso = 0, y_iso = 0;   // isophotal barycentre of f - level (detected pixels)
  double flux_dn = 0;            // isophotal flux: sum of f - level over its pixels
  double flux_sigma_dn = 0;      // 1 sigma of flux_dn (the noise model above)
  double peak_dn = 0;            // brightest pixel, raw value
  int peak_x = 0, peak_y = 0;
  int area_px = 0;
  Window bbox;                   // of its pixels
  double background_dn = 0, rms_dn = 0;  // maps at the peak
  int blob = 0;                  // index of the detected blob; deblended sources share it
  int blob_sources = 1;          // sources in that blob
  std::uint32_t flags = 0;       // SourceFlag
  Centroid centroid;             // the centroider's full result (its flags, ROI, ...)
  double snr() const { return flux_sigma_dn > 0 ? flux_dn / flux_sigma_dn : 0.0; }
};

struct Extraction {
  BackgroundMap background;  // the mesh and its splines (its level and rms images are left empty:
                             // BackgroundRow evaluates them where needed)
  std::vector<Source> sources;
  int blobs = 0;             // blobs detected (after the area limits)
  int deblended_blobs = 0;   // blobs split into more than one source
  int rejected_small = 0, rejected_large = 0;
};

// std::invalid_argument for an empty image or one too small for a mesh box;
// ParamError for bad parameters.
Extraction extract(const ImageF& img, const ExtractParams& p = {});

}  // namespace starsim::analysis
