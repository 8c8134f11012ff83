#pragma once
// `starsim extract FRAME... --out DIR`: the analysis library's source
// extraction (analysis/extract.h) on frame files, starsim's or a camera's
// (FITS, PNG, EXR, TIFF), with an optional compensation model applied to the
// centroids. Frames -> centroids -> compensated centroids without user code.
//
// Outputs (one run folder, committed atomically):
//   STEM.sources.csv    one row per source (columns below), brightest first
//   STEM.sources.fits   the same as a FITS binary table (EXTNAME SOURCES)
//   frames.csv          one row per frame: sources, blobs, deblended blobs,
//                       saturated sources, global background and rms, gain used
//   extract.json        the settings used (centroider JSON, thresholds, model)
// Source columns: id, x, y, sigma_x, sigma_y, [x_corrected, y_corrected],
// x_iso, y_iso, flux_dn, flux_sigma_dn, snr, peak_dn, peak_x, peak_y, area_px,
// bbox_x0, bbox_y0, bbox_width, bbox_height, background_dn, rms_dn, blob,
// blob_sources, flags, centroid_flags, flags_text (flags: extract.h SourceFlag;
// centroid_flags: centroid.h CentroidFlag).
//
// Gain and saturation come from the frame (FITS GAIN / SATURATE, starsim's
// attributes) unless given; without a gain the uncertainties hold the
// background noise only, and a warning says so.
#include <optional>
#include <string>
#include <vector>

#include "starsim/analysis/extract.h"
#include "starsim/analysis/microstep_data.h"
#include "starsim/core/monitor.h"
#include "starsim/io/table.h"

namespace starsim::experiments {

struct ExtractOptions {
  std::vector<std::string> frames;
  std::string out_dir;
  bool force = false;
  analysis::ExtractParams params;     // gain / saturation here override the frame's
  bool gain_given = false, saturation_given = false;
  std::string centroider_text;        // as given (--centroider NAME | FILE.json), for extract.json
  std::string model_json;             // --model: a correction set or position-domain model
  Monitor monitor;
};

// The centroider of `--centroider`: a method name (its defaults) or a JSON
// file of the centroid_factory form. InputError naming the file and key.
analysis::CentroiderParams parse_centroider_option(const std::string& text);

// The sources as STEM.sources.csv holds them (the columns above, with units);
// x_corrected, y_corrected when `corrected` is given (one point per source).
io::Table source_table(const std::vector<analysis::Source>& sources,
                       const std::vector<analysis::Point2>* corrected = nullptr);

// Runs and commits the folder; returns a summary (one line per frame).
// InputError (one line, nothing written) on a missing or unreadable frame,
// two frames with the same stem, a bad model file or bad parameters.
std::string run_extract(const ExtractOptions& opt);

}  // namespace starsim::experiments
