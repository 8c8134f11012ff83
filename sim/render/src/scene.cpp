#include "starsim/core/parallel.h"
#include "starsim/render/scene.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/optics/photometry.h"

namespace starsim::render {

WindowSize window_size(const optics::Psf& psf, const scene::RenderSettings& settings) {
  const double eps = settings.flux_eps, cap = settings.max_radius_px;
  auto outside = [&](double r) { return 1.0 - psf.integrate({-r, r, -r, r}); };
  const double r0 = std::min(psf.radius(eps), cap);
  if (outside(r0) <= eps) return {r0, false};
  // The model's radius hint stops short of flux_eps (an Airy tail): grow the
  // window up to the cap, to the smallest half-size that holds 1 - flux_eps.
  if (r0 >= cap || outside(cap) > eps) return {cap, true};
  double lo = r0, hi = cap;
  for (int it = 0; it < 30 && hi - lo > 1e-3; ++it) {
    const double mid = 0.5 * (lo + hi);
    (outside(mid) > eps ? lo : hi) = mid;
  }
  return {hi, false};
}

double window_radius_px(const optics::Psf& psf, const scene::RenderSettings& settings) {
  return window_size(psf, settings).radius_px;
}

void add_star(ImageD& img, const optics::Psf& psf, double x, double y, double electrons,
              const optics::PixelAperture& ap, const scene::RenderSettings& settings) {
  add_star(img, psf, x, y, electrons, ap, window_radius_px(psf, settings));
}

Window star_window(double x, double y, double r, const Window& b) {
  // Clip in double before converting: the position may be far off the frame.
  const double x0 = std::max(std::floor(x - r), double(b.x0)), x1 = std::min(std::ceil(x + r), double(b.x1() - 1));
  const double y0 = std::max(std::floor(y - r), double(b.y0)), y1 = std::min(std::ceil(y + r), double(b.y1() - 1));
  if (!(x0 <= x1 && y0 <= y1)) return {b.x0, b.y0, 0, 0};
  return {int(x0), int(y0), int(x1 - x0) + 1, int(y1 - y0) + 1};
}

double flux_fraction_on(const optics::Psf& psf, double x, double y, const Window& w) {
  if (w.empty()) return 0.0;
  return psf.integrate({w.x0 - 0.5 - x, w.x1() - 0.5 - x, w.y0 - 0.5 - y, w.y1() - 0.5 - y});
}

void add_star(ImageD& img, const optics::Psf& psf, double x, double y, double electrons,
              const optics::PixelAperture& ap, double r) {
  if (electrons == 0) return;
  const Window w = star_window(x, y, r, img.window());
  if (w.empty()) return;
  std::vector<double> buf(w.pixels());
  psf.integrate_grid(x, y, ap, w.x0, w.y0, w.width, w.height, buf.data());
  for (int j = 0; j < w.height; ++j) {
    double* row = img.row(w.y0 - img.origin_y() + j) + (w.x0 - img.origin_x());
    const double* src = buf.data() + std::size_t(j) * std::size_t(w.width);
    for (int i = 0; i < w.width; ++i) row[i] += electrons * src[i];
  }
}

void add_instance(ImageD& img, const StarInstance& st, const optics::PixelAperture& ap) {
  if (st.track.empty()) {
    add_star(img, *st.psf, st.x_px, st.y_px, st.electrons, ap, st.window_radius_px);
    return;
  }
  for (const auto& s : st.track) add_star(img, *st.psf, s.x_px, s.y_px, st.electrons * s.weight, ap, st.window_radius_px);
}

void instance_rows(const StarInstance& st, double& y_lo, double& y_hi) {
  y_lo = y_hi = st.y_px;
  for (const auto& s : st.track) {
    y_lo = std::min(y_lo, s.y_px);
    y_hi = std::max(y_hi, s.y_px);
  }
  y_lo -= st.window_radius_px;
  y_hi += st.window_radius_px;
}

double instance_flux_on(const StarInstance& st, const Window& frame) {
  auto on = [&](double x, double y) {
    return std::clamp(flux_fraction_on(*st.psf, x, y, star_window(x, y, st.window_radius_px, frame)), 0.0, 1.0);
  };
  if (st.track.empty()) return st.electrons * on(st.x_px, st.y_px);
  double f = 0;
  for (const auto& s : st.track) f += s.weight * on(s.x_px, s.y_px);
  return st.electrons * f;
}

SceneParts SceneParts::of(const scene::Scenario& s) {
  return {s.camera_model(), s.detector, s.render, s.exposure_s};
}

StarInstance point_star(double x_px, double y_px, double electrons, optics::PsfPtr psf, double radius_px) {
  StarInstance in;
  in.x_px = x_px;
  in.y_px = y_px;
  in.electrons = electrons;
  in.psf = std::move(psf);
  in.window_radius_px = radius_px;
  return in;
}

Scene::Scene(SceneParts parts, std::vector<StarInstance> stars)
    : parts_(std::move(parts)), detector_(std::make_shared<const detector::Detector>(parts_.detector)),
      stars_(std::move(stars)) {}

Scene Scene::with_stars(std::vector<StarInstance> stars) const {
  Scene out = *this;
  out.stars_ = std::move(stars);
  out.warnings_.clear();
  return out;
}

Scene::Scene(const scene::Scenario& s)
    : parts_(SceneParts::of(s)), detector_(std::make_shared<const detector::Detector>(s.detector)) {
  const optics::Camera& camera_ = parts_.camera;
  stars_.reserve(s.stars.size());
  for (const auto& st : s.stars) {
    StarInstance in;
    in.id = st.id;
    if (st.x_px) {
      in.x_px = *st.x_px;
      in.y_px = *st.y_px;
      const auto fa = camera_.field_angles(in.x_px, in.y_px);
      in.field_x_deg = fa.x_deg;
      in.field_y_deg = fa.y_deg;
    } else {
      in.field_x_deg = *st.field_x_deg;
      in.field_y_deg = *st.field_y_deg;
      const auto px = camera_.project(in.field_x_deg, in.field_y_deg);
      in.x_px = px.x_px;
      in.y_px = px.y_px;
    }
    in.magnitude = st.magnitude;
    in.electrons = (st.electrons ? *st.electrons
                                 : optics::Photometry(s.photometry).electrons(*st.magnitude, s.exposure_s)) *
                   camera_.relative_illumination(in.field_x_deg, in.field_y_deg);
    in.psf = scene::build_psf(st.psf ? *st.psf : s.psf, in.field_x_deg, in.field_y_deg);
    const WindowSize ws = window_size(*in.psf, s.render);
    in.window_radius_px = ws.radius_px;
    in.window_capped = ws.capped;
    const Window frame = detector_->frame();
    in.in_frame = in.x_px >= -0.5 && in.x_px < frame.width - 0.5 && in.y_px >= -0.5 && in.y_px < frame.height - 0.5;
    const Window w = star_window(in.x_px, in.y_px, in.window_radius_px, frame);
    // Memory of the star's window image (add_star's buffer), checked before rendering.
    const std::string where = st.where.empty() ? s.file : st.where;
    check_memory(8.0 * double(w.pixels()), where + ": star " + std::to_string(in.id), "its render window");
    in.flux_in_frame_e = in.electrons * std::clamp(flux_fraction_on(*in.psf, in.x_px, in.y_px, w), 0.0, 1.0);
    note_flux(in, where);
    stars_.push_back(std::move(in));
  }
}

void Scene::note_flux(const StarInstance& in, const std::string& where) {
  if (in.electrons <= 0) return;
  const double kept = in.flux_in_frame_e / in.electrons, slack = 2.0 * parts_.render.flux_eps + 1e-12;
  if (1.0 - kept <= slack) return;
  std::ostringstream os;
  os << std::setprecision(4) << where << ": star " << in.id << " at pixel (" << in.x_px << ", " << in.y_px << ")";
  const Window frame = detector_->frame();
  if (kept == 0) {
    if (!in.in_frame) os << " is outside the " << frame.width << " x " << frame.height << " frame";
    os << ": nothing of it is rendered";
  } else {
    // Split the loss: outside the window (its radius cap), then off the frame edge.
    const Window whole = star_window(in.x_px, in.y_px, in.window_radius_px,
                                     {-(1 << 29), -(1 << 29), 1 << 30, 1 << 30});  // unbounded (positions are within 1e7 px)
    const double in_window = std::clamp(flux_fraction_on(*in.psf, in.x_px, in.y_px, whole), 0.0, 1.0);
    os << ": " << 100.0 * (1.0 - kept) << "% of its flux is not rendered (";
    if (1.0 - in_window > slack) {
      os << 100.0 * (1.0 - in_window) << "% outside its " << in.window_radius_px << " px window, ";
      os << (in.window_capped ? "render.max_radius_px" : "the PSF model's radius");
      if (in_window - kept > slack) os << "; ";
    }
    if (in_window - kept > slack) os << 100.0 * (in_window - kept) << "% off the frame edge";
    os << ")";
  }
  os << "; the truth table records flux_in_frame_e";
  warnings_.push_back(os.str());
}

ImageD Scene::expected_electrons(const Window& w) const {
  ImageD img(w, 0.0);
  const auto ap = detector_->aperture();
  for (const auto& st : stars_) add_instance(img, st, ap);
  return img;
}

ImageF Scene::render(std::uint32_t frame, std::uint64_t seed, const Window& w) const {
  ImageF out(w);
  render_into(out, frame, seed);
  return out;
}

void Scene::render_into(ImageF& out, std::uint32_t frame, std::uint64_t seed,
                        const detector::FixedPattern* patterns) const {
  const Window w = out.window();
  if (parts_.detector.full_well.blooming) {  // blooming moves charge along whole columns: no bands
    out = detector_->expose(expected_electrons(w), parts_.exposure_s, seed, frame, patterns);
    return;
  }
  // Each pixel's expected electrons are the sum over stars in star order of
  // the PSF integral over that pixel, whatever window it is computed in, and
  // the detector is a per-pixel function: bands give the same bytes.
  constexpr int kBand = 32;
  const auto ap = detector_->aperture();
  const int bands = (w.height + kBand - 1) / kBand;
  starsim::parallel_for(0, bands, [&](int b) {
    const Window bw{w.x0, w.y0 + b * kBand, w.width, std::min(kBand, w.height - b * kBand)};
    ImageD e(bw, 0.0);
    for (const auto& st : stars_) {
      double lo = 0, hi = 0;
      instance_rows(st, lo, hi);
      if (hi < bw.y0 - 1 || lo > bw.y1() + 1) continue;
      add_instance(e, st, ap);
    }
    const ImageF dn = detector_->expose(e, parts_.exposure_s, seed, frame, patterns);
    for (int y = 0; y < bw.height; ++y)
      std::copy(dn.row(y), dn.row(y) + bw.width, out.row(bw.y0 - w.y0 + y));
  });
}

}  // namespace starsim::render
