#pragma once
// A small SVG line/scatter plot writer for the reports (the seed's Fig. 4, 6
// and 8: DX against UX with fitted curves, residuals, position errors): axes
// with "nice" ticks (1, 2, 5 x 10^k), tick labels, axis labels, a title and a
// legend. Non-finite points are skipped. Pure function of its input.
// Sweeps add: a shaded band per series (y_lo..y_hi, e.g. +-1 standard error),
// a logarithmic x axis, categorical x ticks, and heat maps with a colour bar.
#include <optional>
#include <string>
#include <vector>

namespace starsim::experiments {

struct PlotSeries {
  enum class Style { Markers, Line };
  std::string label;
  std::vector<double> x, y;
  Style style = Style::Markers;
  std::string color = "#1f77b4";  // any SVG colour
  std::vector<double> y_lo, y_hi;  // optional band (same length as x), drawn under the series
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::optional<double> x_min, x_max, y_min, y_max;  // unset: from the data
  std::vector<PlotSeries> series;
  int width_px = 640, height_px = 400;
  bool x_log = false;                      // log10 x axis (x > 0)
  std::vector<std::string> x_categories;   // non-empty: x is 0..n-1, ticks labelled with these
};

// A heat map: z[iy * x_ticks.size() + ix] (NaN: blank cell), one cell per
// (x, y) pair of a two-axis sweep, each cell labelled with its value, and a
// colour bar (viridis-like) from min to max.
struct HeatmapSpec {
  std::string title, x_label, y_label, z_label;
  std::vector<std::string> x_ticks, y_ticks;
  std::vector<double> z;
  int width_px = 640, height_px = 440;
  // Optional, one entry per cell (empty: unused):
  std::vector<char> faint;   // 1: not significant: hatched, value in parentheses
  std::vector<char> region;  // a thick contour is drawn between cells of different region
  std::string footnote;      // one line under the plot (what the marks mean)
  std::optional<double> z_min, z_max;  // colour range (values beyond take the end colour); unset: data range
};
std::string render_heatmap_svg(const HeatmapSpec& h);

// The SVG document. std::invalid_argument if a series has x and y of different lengths.
std::string render_svg(const PlotSpec& plot);

// Tick positions covering [lo, hi] with about `target` intervals (1, 2, 5 x 10^k steps).
std::vector<double> nice_ticks(double lo, double hi, int target = 5);

}  // namespace starsim::experiments
