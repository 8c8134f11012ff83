#pragma once
// A small SVG line/scatter plot writer for the reports (the seed's Fig. 4, 6
// and 8: DX against UX with fitted curves, residuals, position errors): axes
// with "nice" ticks (1, 2, 5 x 10^k), tick labels, axis labels, a title and a
// legend. Non-finite points are skipped. Pure function of its input.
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
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::optional<double> x_min, x_max, y_min, y_max;  // unset: from the data
  std::vector<PlotSeries> series;
  int width_px = 640, height_px = 400;
};

// The SVG document. std::invalid_argument if a series has x and y of different lengths.
std::string render_svg(const PlotSpec& plot);

// Tick positions covering [lo, hi] with about `target` intervals (1, 2, 5 x 10^k steps).
std::vector<double> nice_ticks(double lo, double hi, int target = 5);

}  // namespace starsim::experiments
