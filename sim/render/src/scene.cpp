#include "starsim/render/scene.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <tbb/parallel_for.h>

#include "starsim/core/error.h"
#include "starsim/optics/photometry.h"

namespace starsim::render {

double window_radius_px(const optics::Psf& psf, const scene::RenderSettings& settings) {
  return std::min(psf.radius(settings.flux_eps), double(settings.max_radius_px));
}

void add_star(ImageD& img, const optics::Psf& psf, double x, double y, double electrons,
              const optics::PixelAperture& ap, const scene::RenderSettings& settings) {
  add_star(img, psf, x, y, electrons, ap, window_radius_px(psf, settings));
}

void add_star(ImageD& img, const optics::Psf& psf, double x, double y, double electrons,
              const optics::PixelAperture& ap, double r) {
  if (electrons == 0) return;
  const Window star{int(std::floor(x - r)), int(std::floor(y - r)), 0, 0};
  const Window sw{star.x0, star.y0, int(std::ceil(x + r)) - star.x0 + 1, int(std::ceil(y + r)) - star.y0 + 1};
  const Window w = sw.intersect(img.window());
  if (w.empty()) return;
  std::vector<double> buf(w.pixels());
  psf.integrate_grid(x, y, ap, w.x0, w.y0, w.width, w.height, buf.data());
  for (int j = 0; j < w.height; ++j) {
    double* row = img.row(w.y0 - img.origin_y() + j) + (w.x0 - img.origin_x());
    const double* src = buf.data() + std::size_t(j) * std::size_t(w.width);
    for (int i = 0; i < w.width; ++i) row[i] += electrons * src[i];
  }
}

Scene::Scene(const scene::Scenario& s) : s_(s), camera_(s.camera_model()), detector_(s.detector) {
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
    in.electrons = st.electrons ? *st.electrons
                                : optics::Photometry(s.photometry).electrons(*st.magnitude, s.exposure_s);
    in.psf = scene::build_psf(st.psf ? *st.psf : s.psf, in.field_x_deg, in.field_y_deg);
    in.window_radius_px = window_radius_px(*in.psf, s.render);
    stars_.push_back(std::move(in));
  }
}

ImageD Scene::expected_electrons(const Window& w) const {
  ImageD img(w, 0.0);
  const auto ap = detector_.aperture();
  for (const auto& st : stars_) add_star(img, *st.psf, st.x_px, st.y_px, st.electrons, ap, st.window_radius_px);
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
  if (s_.detector.full_well.blooming) {  // blooming moves charge along whole columns: no bands
    out = detector_.expose(expected_electrons(w), s_.exposure_s, seed, frame, patterns);
    return;
  }
  // Each pixel's expected electrons are the sum over stars in star order of
  // the PSF integral over that pixel, whatever window it is computed in, and
  // the detector is a per-pixel function: bands give the same bytes.
  constexpr int kBand = 32;
  const auto ap = detector_.aperture();
  const int bands = (w.height + kBand - 1) / kBand;
  tbb::parallel_for(0, bands, [&](int b) {
    const Window bw{w.x0, w.y0 + b * kBand, w.width, std::min(kBand, w.height - b * kBand)};
    ImageD e(bw, 0.0);
    for (const auto& st : stars_) {
      const double r = st.window_radius_px;
      if (st.y_px + r < bw.y0 - 1 || st.y_px - r > bw.y1() + 1) continue;
      add_star(e, *st.psf, st.x_px, st.y_px, st.electrons, ap, r);
    }
    const ImageF dn = detector_.expose(e, s_.exposure_s, seed, frame, patterns);
    for (int y = 0; y < bw.height; ++y)
      std::copy(dn.row(y), dn.row(y) + bw.width, out.row(bw.y0 - w.y0 + y));
  });
}

}  // namespace starsim::render
