// SVG plots for the micro-step reports (svg_plot.h).
#include "starsim/experiments/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace starsim::experiments {

namespace {

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

// Tick label with as many decimals as the step needs.
std::string tick_label(double v, double step) {
  const int dec = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", dec, std::abs(v) < 0.5 * step * 1e-6 ? 0.0 : v);
  return b;
}

// The document's start: size, white background, title centred at x.
void open_svg(std::ostringstream& o, int w, int h, const std::string& title, double x) {
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w
    << ' ' << h << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << num(x) << "\" y=\"20\" text-anchor=\"middle\" font-size=\"13\">" << escape(title) << "</text>\n";
}

// The x label centred at (x, y), the y label rotated at (16, y_mid).
void axis_labels(std::ostringstream& o, const std::string& x_label, const std::string& y_label, double x, double y,
                 double y_mid) {
  o << "<text x=\"" << num(x) << "\" y=\"" << num(y) << "\" text-anchor=\"middle\">" << escape(x_label) << "</text>\n";
  o << "<text transform=\"translate(16 " << num(y_mid) << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label)
    << "</text>\n";
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;  // the 1, 2, 5 x 10^k step nearest to raw (in ratio)
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (std::abs(std::log(m * mag / raw)) < std::abs(std::log(step / raw))) step = m * mag;
  std::vector<double> t;
  for (long long k = (long long)std::ceil(lo / step - 1e-9); double(k) * step <= hi + 1e-9 * step; ++k)
    t.push_back(k == 0 ? 0.0 : double(k) * step);
  return t;
}

namespace {

// The plot area: the data range and where it is drawn.
struct PlotArea {
  double x0, x1, y0, y1;                              // data range
  double L = 72, R = 16, T = 34, B = 48;  // margins (px)
  double pw = 0, ph = 0, H = 0;           // plot size, image height (px)
  double X(double v) const { return L + (v - x0) / (x1 - x0) * pw; }
  double Y(double v) const { return T + (y1 - v) / (y1 - y0) * ph; }
};

// The data range of the series (and bands), the spec's limits, 5% headroom.
PlotArea plot_area(const PlotSpec& p) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& s : p.series) {
    if (s.x.size() != s.y.size()) throw std::invalid_argument("render_svg: series '" + s.label + "' x/y sizes differ");
    const bool band = !s.y_lo.empty() || !s.y_hi.empty();
    if (band && (s.y_lo.size() != s.x.size() || s.y_hi.size() != s.x.size()))
      throw std::invalid_argument("render_svg: series '" + s.label + "' band sizes differ from x");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
      if (band && std::isfinite(s.y_lo[i]) && std::isfinite(s.y_hi[i])) {
        y0 = std::min(y0, s.y_lo[i]);
        y1 = std::max(y1, s.y_hi[i]);
      }
    }
  }
  if (!p.x_categories.empty()) {
    x0 = -0.5;
    x1 = double(p.x_categories.size()) - 0.5;
  }
  if (x0 > x1) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (p.x_min) x0 = *p.x_min;
  if (p.x_max) x1 = *p.x_max;
  if (p.y_min) y0 = *p.y_min;
  if (p.y_max) y1 = *p.y_max;
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) {
    const double d = std::max(1e-6, std::abs(y0) * 0.1);
    y0 -= d;
    y1 += d;
  }
  if (!p.y_min && !p.y_max) {  // 5% headroom
    const double d = 0.05 * (y1 - y0);
    y0 -= d;
    y1 += d;
  }
  PlotArea a{x0, x1, y0, y1};
  a.pw = p.width_px - a.L - a.R;
  a.ph = p.height_px - a.T - a.B;
  a.H = p.height_px;
  return a;
}

// Grid, ticks, tick labels and axis labels.
void draw_axes(std::ostringstream& o, const PlotSpec& p, const PlotArea& a) {
  const double x0 = a.x0, x1 = a.x1, y0 = a.y0, y1 = a.y1, L = a.L, T = a.T, pw = a.pw, ph = a.ph, H = a.H;
  auto X = [&](double v) { return a.X(v); };
  auto Y = [&](double v) { return a.Y(v); };
  std::vector<double> xt = nice_ticks(x0, x1, 5);
  const auto yt = nice_ticks(y0, y1, 6);
  std::vector<std::string> xlabels;
  if (!p.x_categories.empty()) {
    xt.clear();
    for (std::size_t i = 0; i < p.x_categories.size(); ++i) {
      xt.push_back(double(i));
      xlabels.push_back(p.x_categories[i]);
    }
  } else if (p.x_log) {  // decades, with 2 and 5 when the range is short
    xt.clear();
    const double span = x1 - x0;
    for (int k = int(std::floor(x0)) - 1; k <= int(std::ceil(x1)); ++k)
      for (double m : {1.0, 2.0, 5.0}) {
        if (span > 3 && m != 1.0) continue;
        const double v = double(k) + std::log10(m);
        if (v < x0 - 1e-9 || v > x1 + 1e-9) continue;
        xt.push_back(v);
        char b[32];
        std::snprintf(b, sizeof b, "%g", m * std::pow(10.0, k));
        xlabels.push_back(b);
      }
  }
  const double xs = xt.size() > 1 ? xt[1] - xt[0] : 1, ys = yt.size() > 1 ? yt[1] - yt[0] : 1;
  o << "<g stroke=\"#e5e5e5\" stroke-width=\"1\">\n";
  for (double v : xt) o << "<line x1=\"" << num(X(v)) << "\" y1=\"" << num(T) << "\" x2=\"" << num(X(v)) << "\" y2=\"" << num(T + ph) << "\"/>\n";
  for (double v : yt) o << "<line x1=\"" << num(L) << "\" y1=\"" << num(Y(v)) << "\" x2=\"" << num(L + pw) << "\" y2=\"" << num(Y(v)) << "\"/>\n";
  o << "</g>\n";
  if (y0 < 0 && y1 > 0)
    o << "<line x1=\"" << num(L) << "\" y1=\"" << num(Y(0)) << "\" x2=\"" << num(L + pw) << "\" y2=\"" << num(Y(0))
      << "\" stroke=\"#999\" stroke-width=\"1\"/>\n";
  o << "<rect x=\"" << num(L) << "\" y=\"" << num(T) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (std::size_t k = 0; k < xt.size(); ++k) {
    const double v = xt[k];
    o << "<line x1=\"" << num(X(v)) << "\" y1=\"" << num(T + ph) << "\" x2=\"" << num(X(v)) << "\" y2=\"" << num(T + ph + 5)
      << "\" stroke=\"black\"/>\n";
    o << "<text x=\"" << num(X(v)) << "\" y=\"" << num(T + ph + 17) << "\" text-anchor=\"middle\">"
      << (xlabels.empty() ? tick_label(v, xs) : escape(xlabels[k])) << "</text>\n";
  }
  for (double v : yt) {
    o << "<line x1=\"" << num(L - 5) << "\" y1=\"" << num(Y(v)) << "\" x2=\"" << num(L) << "\" y2=\"" << num(Y(v))
      << "\" stroke=\"black\"/>\n";
    o << "<text x=\"" << num(L - 8) << "\" y=\"" << num(Y(v) + 4) << "\" text-anchor=\"end\">" << tick_label(v, ys)
      << "</text>\n";
  }
  axis_labels(o, p.x_label, p.y_label, L + pw / 2, H - 10, T + ph / 2);
}

// The series, clipped to the plot area: bands first, under every line.
void draw_series(std::ostringstream& o, const PlotSpec& p, const PlotArea& a) {
  const double L = a.L, T = a.T, pw = a.pw, ph = a.ph;
  auto X = [&](double v) { return a.X(v); };
  auto Y = [&](double v) { return a.Y(v); };
  o << "<clipPath id=\"area\"><rect x=\"" << num(L) << "\" y=\"" << num(T) << "\" width=\"" << num(pw)
    << "\" height=\"" << num(ph) << "\"/></clipPath>\n<g clip-path=\"url(#area)\">\n";
  for (const auto& s : p.series) {  // bands first, under every line
    if (s.y_lo.empty()) continue;
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y_lo[i]) && std::isfinite(s.y_hi[i])) idx.push_back(i);
    if (idx.size() < 2) continue;
    o << "<polygon fill=\"" << escape(s.color) << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"";
    for (std::size_t k = 0; k < idx.size(); ++k) o << (k ? " " : "") << num(X(s.x[idx[k]])) << ',' << num(Y(s.y_hi[idx[k]]));
    for (std::size_t k = idx.size(); k-- > 0;) o << ' ' << num(X(s.x[idx[k]])) << ',' << num(Y(s.y_lo[idx[k]]));
    o << "\"/>\n";
  }
  for (const auto& s : p.series) {
    if (s.style == PlotSeries::Style::Line) {
      o << "<polyline fill=\"none\" stroke=\"" << escape(s.color) << "\" stroke-width=\"1.6\" points=\"";
      bool first = true;
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        o << (first ? "" : " ") << num(X(s.x[i])) << ',' << num(Y(s.y[i]));
        first = false;
      }
      o << "\"/>\n";
    } else {
      o << "<g fill=\"" << escape(s.color) << "\">\n";
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        o << "<circle cx=\"" << num(X(s.x[i])) << "\" cy=\"" << num(Y(s.y[i])) << "\" r=\"2.2\"/>\n";
      }
      o << "</g>\n";
    }
  }
  o << "</g>\n";
}

// The legend, top right.
void draw_legend(std::ostringstream& o, const PlotSpec& p, const PlotArea& a) {
  const double L = a.L, T = a.T, pw = a.pw;
  const double lx = L + pw - 8, ly = T + 8, lh = 15;
  double lw = 0;
  for (const auto& s : p.series) lw = std::max(lw, 6.2 * double(s.label.size()));
  lw += 34;
  o << "<rect x=\"" << num(lx - lw) << "\" y=\"" << num(ly) << "\" width=\"" << num(lw) << "\" height=\""
    << num(lh * double(p.series.size()) + 6) << "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#bbb\"/>\n";
  for (std::size_t i = 0; i < p.series.size(); ++i) {
    const auto& s = p.series[i];
    const double yy = ly + 3 + lh * (double(i) + 0.5);
    if (s.style == PlotSeries::Style::Line)
      o << "<line x1=\"" << num(lx - lw + 6) << "\" y1=\"" << num(yy) << "\" x2=\"" << num(lx - lw + 24) << "\" y2=\""
        << num(yy) << "\" stroke=\"" << escape(s.color) << "\" stroke-width=\"2\"/>\n";
    else
      o << "<circle cx=\"" << num(lx - lw + 15) << "\" cy=\"" << num(yy) << "\" r=\"3\" fill=\"" << escape(s.color)
        << "\"/>\n";
    o << "<text x=\"" << num(lx - lw + 30) << "\" y=\"" << num(yy + 4) << "\">" << escape(s.label) << "</text>\n";
  }
}

}  // namespace

std::string render_svg(const PlotSpec& spec) {
  // A log x axis is drawn as a linear axis of log10(x).
  PlotSpec p = spec;
  if (p.x_log)
    for (auto& s : p.series)
      for (double& v : s.x) v = v > 0 ? std::log10(v) : std::nan("");
  if (p.x_log && p.x_min) p.x_min = std::log10(*p.x_min);
  if (p.x_log && p.x_max) p.x_max = std::log10(*p.x_max);
  const PlotArea a = plot_area(p);
  std::ostringstream o;
  open_svg(o, p.width_px, p.height_px, p.title, a.L + a.pw / 2);
  draw_axes(o, p, a);
  draw_series(o, p, a);
  draw_legend(o, p, a);
  o << "</svg>\n";
  return o.str();
}

namespace {

// Colour of t in [0, 1] on a viridis-like ramp (linear between 5 anchors of
// matplotlib's viridis).
std::string ramp(double t) {
  static const double c[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, int(t));
  const double f = t - i;
  char b[16];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", int(std::lround(c[i][0] + f * (c[i + 1][0] - c[i][0]))),
                int(std::lround(c[i][1] + f * (c[i + 1][1] - c[i][1]))),
                int(std::lround(c[i][2] + f * (c[i + 1][2] - c[i][2]))));
  return b;
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

}  // namespace

std::string render_heatmap_svg(const HeatmapSpec& h) {
  const std::size_t nx = h.x_ticks.size(), ny = h.y_ticks.size();
  if (nx == 0 || ny == 0 || h.z.size() != nx * ny)
    throw std::invalid_argument("render_heatmap_svg: z must hold x_ticks.size() * y_ticks.size() values");
  if ((!h.faint.empty() && h.faint.size() != nx * ny) || (!h.region.empty() && h.region.size() != nx * ny))
    throw std::invalid_argument("render_heatmap_svg: faint and region need one entry per cell");
  double z0 = 1e300, z1 = -1e300;
  for (double v : h.z)
    if (std::isfinite(v)) z0 = std::min(z0, v), z1 = std::max(z1, v);
  if (z0 > z1) z0 = 0, z1 = 1;
  if (h.z_min) z0 = *h.z_min;
  if (h.z_max) z1 = *h.z_max;
  if (!(z1 > z0)) z1 = z0 + std::max(1e-12, std::abs(z0) * 1e-6);
  const double W = h.width_px, H = h.height_px;
  const double L = 86, R = 96, T = 34, B = h.footnote.empty() ? 52 : 70;
  const double pw = W - L - R, ph = H - T - B, cw = pw / double(nx), chh = ph / double(ny);
  std::ostringstream o;
  open_svg(o, h.width_px, h.height_px, h.title, L + pw / 2);
  if (!h.faint.empty())
    o << "<defs><pattern id=\"ns\" width=\"6\" height=\"6\" patternUnits=\"userSpaceOnUse\">"
         "<path d=\"M0,6 L6,0\" stroke=\"#808080\" stroke-width=\"1\"/></pattern></defs>\n";
  for (std::size_t iy = 0; iy < ny; ++iy)
    for (std::size_t ix = 0; ix < nx; ++ix) {
      const double v = h.z[iy * nx + ix];
      const double x = L + cw * double(ix), y = T + ph - chh * double(iy + 1);  // y grows upward
      const double t = std::clamp((v - z0) / (z1 - z0), 0.0, 1.0);
      o << "<rect x=\"" << num(x) << "\" y=\"" << num(y) << "\" width=\"" << num(cw) << "\" height=\"" << num(chh)
        << "\" fill=\"" << (std::isfinite(v) ? ramp(t) : std::string("#ffffff")) << "\" stroke=\"white\"/>\n";
      const bool faint = !h.faint.empty() && h.faint[iy * nx + ix];
      if (faint)
        o << "<rect x=\"" << num(x) << "\" y=\"" << num(y) << "\" width=\"" << num(cw) << "\" height=\"" << num(chh)
          << "\" fill=\"url(#ns)\" stroke=\"none\"/>\n";
      if (std::isfinite(v) && cw > 28 && chh > 12)
        o << "<text x=\"" << num(x + cw / 2) << "\" y=\"" << num(y + chh / 2 + 4) << "\" text-anchor=\"middle\" fill=\""
          << (t > 0.6 ? "black" : "white") << "\">" << (faint ? "(" : "") << short_number(v) << (faint ? ")" : "")
          << "</text>\n";
    }
  // The contour between regions: cell edges whose two sides differ.
  if (!h.region.empty()) {
    auto reg = [&](std::size_t ix, std::size_t iy) { return h.region[iy * nx + ix]; };
    for (std::size_t iy = 0; iy < ny; ++iy)
      for (std::size_t ix = 0; ix < nx; ++ix) {
        const double x = L + cw * double(ix), y = T + ph - chh * double(iy + 1);
        if (ix + 1 < nx && reg(ix, iy) != reg(ix + 1, iy))
          o << "<line x1=\"" << num(x + cw) << "\" y1=\"" << num(y) << "\" x2=\"" << num(x + cw) << "\" y2=\""
            << num(y + chh) << "\" stroke=\"#d62728\" stroke-width=\"3\"/>\n";
        if (iy + 1 < ny && reg(ix, iy) != reg(ix, iy + 1))
          o << "<line x1=\"" << num(x) << "\" y1=\"" << num(y) << "\" x2=\"" << num(x + cw) << "\" y2=\"" << num(y)
            << "\" stroke=\"#d62728\" stroke-width=\"3\"/>\n";
      }
  }
  o << "<rect x=\"" << num(L) << "\" y=\"" << num(T) << "\" width=\"" << num(pw) << "\" height=\"" << num(ph)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (std::size_t ix = 0; ix < nx; ++ix)
    o << "<text x=\"" << num(L + cw * (double(ix) + 0.5)) << "\" y=\"" << num(T + ph + 16) << "\" text-anchor=\"middle\">"
      << escape(h.x_ticks[ix]) << "</text>\n";
  for (std::size_t iy = 0; iy < ny; ++iy)
    o << "<text x=\"" << num(L - 6) << "\" y=\"" << num(T + ph - chh * (double(iy) + 0.5) + 4)
      << "\" text-anchor=\"end\">" << escape(h.y_ticks[iy]) << "</text>\n";
  axis_labels(o, h.x_label, h.y_label, L + pw / 2, H - (h.footnote.empty() ? 12 : 30), T + ph / 2);
  if (!h.footnote.empty())
    o << "<text x=\"" << num(L + pw / 2) << "\" y=\"" << num(H - 8) << "\" text-anchor=\"middle\" font-size=\"11\">"
      << escape(h.footnote) << "</text>\n";
  // Colour bar: 32 steps, labelled at its ends and middle.
  const double bx = L + pw + 18, bw = 16;
  for (int k = 0; k < 32; ++k) {
    const double y = T + ph - ph * double(k + 1) / 32.0;
    o << "<rect x=\"" << num(bx) << "\" y=\"" << num(y) << "\" width=\"" << num(bw) << "\" height=\"" << num(ph / 32.0 + 0.5)
      << "\" fill=\"" << ramp((k + 0.5) / 32.0) << "\"/>\n";
  }
  o << "<rect x=\"" << num(bx) << "\" y=\"" << num(T) << "\" width=\"" << num(bw) << "\" height=\"" << num(ph)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (double f : {0.0, 0.5, 1.0})
    o << "<text x=\"" << num(bx + bw + 4) << "\" y=\"" << num(T + ph - ph * f + 4) << "\">" << short_number(z0 + f * (z1 - z0))
      << "</text>\n";
  o << "<text transform=\"translate(" << num(W - 8) << ' ' << num(T + ph / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
    << escape(h.z_label) << "</text>\n";
  o << "</svg>\n";
  return o.str();
}

}  // namespace starsim::experiments
