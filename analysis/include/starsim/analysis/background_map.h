#pragma once
// Background and noise maps on a mesh, as SExtractor and SEP make them
// (Bertin & Arnouts 1996, A&AS 117, 393, sec. 3.1), for frames whose
// background varies (vignetting, stray light, gradients): one estimate per
// box of the mesh, a median filter over the mesh, then bicubic-spline
// interpolation to every pixel.
//
//   parameter      unit   default  meaning
//   box_px         px     64       mesh box size (square boxes; the last row and column may be smaller)
//   filter_boxes   boxes  3        median filter over the mesh, odd (1 = none)
//   clip_sigma     1      3        kappa of the iterative clipping around the median
//   Accuracy knob:
//   max_iterations 1      100      clipping passes
//
// Per box (as SExtractor's backstat/backguess, on the sorted sample instead of
// a histogram): mean and sigma of the finite pixels; keep mean +- 2 sigma;
// then clip at median +- clip_sigma sigma until sigma changes by less than
// 1e-4 (relative). Level: the mode estimate 2.5 median - 1.5 mean when
// |mean - median| < 0.3 sigma, else the median (a crowded box); rms: sigma.
// Integer data (raw DN) get the grouped median (the median of the unit-wide
// bins, interpolated within its bin), so the level is not quantised to 1 DN.
// A box with fewer than half its pixels finite is bad and takes the mean of
// its nearest good boxes before the filter. The filter's window shrinks
// symmetrically near the mesh's edges (an edge box is filtered along the edge
// only), as SExtractor's, so that a gradient does not bias the edge boxes. Nodes sit at the box centres;
// natural cubic splines along y through each mesh column, then along x
// (the end intervals' cubics continue beyond the outer nodes).
#include <vector>

#include "starsim/core/image.h"

namespace starsim::analysis {

struct BackgroundMapParams {
  int box_px = 64;
  int filter_boxes = 3;
  double clip_sigma = 3.0;
  int max_iterations = 100;
  // Throws ParamError("box_px" | "filter_boxes" | "clip_sigma" | "max_iterations", reason).
  void validate() const;
};

struct BackgroundMap {
  int nx = 0, ny = 0;                     // mesh boxes along x and y
  int box_px = 0;
  std::vector<double> mesh_level, mesh_rms;  // nx * ny, row-major, after the filter
  ImageF level, rms;                      // per pixel, same window as the frame (empty from estimate_background_mesh)
  double global_level = 0, global_rms = 0;   // medians of the mesh (SEP's globalback, globalrms)
  std::size_t nonfinite_px = 0;           // pixels of the frame that are NaN or infinite
  // The splines: node positions (frame-relative px) and, per mesh column,
  // the second derivatives along y of the level and rms.
  Window frame;
  std::vector<double> node_x, node_y;
  std::vector<std::vector<double>> col_m_level, col_m_rms;
};

// std::invalid_argument for an empty image or an image without one good box.
BackgroundMap estimate_background_map(const ImageF& img, const BackgroundMapParams& p = {});
// The same without the per-pixel images (level, rms stay empty): the mesh and
// its splines, which background_row() evaluates where they are needed.
BackgroundMap estimate_background_mesh(const ImageF& img, const BackgroundMapParams& p = {});

// One row of the map's splines (the row splines through the mesh columns'
// values at y), for evaluating many pixels of that row.
class BackgroundRow {
 public:
  BackgroundRow(const BackgroundMap& m, int y);  // y frame-relative
  // Columns x0 .. x0 + n - 1 (frame-relative); either output may be null.
  void eval(int x0, int n, float* level, float* rms) const;

 private:
  const BackgroundMap* m_;
  std::vector<double> node_[2], m2_[2];
};

// Level and rms of the map's row y (frame-relative, 0 <= y < frame height) at
// columns x0 .. x0 + n - 1 (frame-relative), as estimate_background_map's
// images hold them (the same numbers). Either output may be null.
void background_row(const BackgroundMap& m, int y, int x0, int n, float* level, float* rms);

}  // namespace starsim::analysis
