#include "starsim/render/scene.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "starsim/core/error.h"
#include "starsim/optics/photometry.h"

namespace starsim::render {

void add_star(ImageD& img, const optics::Psf& psf, double x, double y, double electrons,
              const optics::PixelAperture& ap, const scene::RenderSettings& settings) {
  if (electrons == 0) return;
  const double r = std::min(psf.radius(settings.flux_eps), double(settings.max_radius_px));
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

Scene::Scene(const scene::Scenario& s) : s_(s), camera_(s.camera), detector_(s.detector) {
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
    stars_.push_back(std::move(in));
  }
}

ImageD Scene::expected_electrons(const Window& w) const {
  ImageD img(w, 0.0);
  const auto ap = detector_.aperture();
  for (const auto& st : stars_) add_star(img, *st.psf, st.x_px, st.y_px, st.electrons, ap, s_.render);
  return img;
}

ImageF Scene::render(std::uint32_t frame, std::uint64_t seed, const Window& w) const {
  return detector_.expose(expected_electrons(w), s_.exposure_s, seed, frame);
}

}  // namespace starsim::render
