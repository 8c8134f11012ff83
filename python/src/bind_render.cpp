// pystarsim.Scene and pystarsim.Detector: the one render path of every
// experiment (render::Scene) and the EMVA 1288 detector chain, with frames
// handed to numpy without copies and the GIL released while they render.
#include <pybind11/stl.h>

#include <cmath>
#include <optional>

#include "convert.h"
#include "starsim/core/limits.h"
#include "scenario_source.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/render/scene.h"

namespace pystarsim {

namespace {

using starsim::Window;
using WindowArg = std::optional<std::tuple<int, int, int, int>>;

struct PyScene {
  starsim::scene::Scenario scenario;  // seed, frames, the PSF spec
  std::shared_ptr<const starsim::render::Scene> scene;
};

Window window_of(const PyScene& s, const WindowArg& w) {
  const Window frame = s.scene->frame();
  if (!w) {
    starsim::scene::check_frame_memory(s.scenario);  // as `starsim render` checks it
    return frame;
  }
  const auto [x0, y0, ww, hh] = *w;
  const Window out{x0, y0, ww, hh};
  if (ww > 0 && hh > 0)
    starsim::check_memory(40.0 * double(ww) * double(hh), s.scenario.frame_where,
                          "a " + std::to_string(ww) + " x " + std::to_string(hh) + " px window");
  if (ww <= 0 || hh <= 0 || out.intersect(frame) != out)
    throw py::value_error("window (x0, y0, width, height) = (" + std::to_string(x0) + ", " + std::to_string(y0) +
                          ", " + std::to_string(ww) + ", " + std::to_string(hh) + ") must be non-empty and inside the " +
                          std::to_string(frame.width) + " x " + std::to_string(frame.height) + " frame");
  return out;
}

std::uint64_t seed_of(const PyScene& s, const py::handle& seed) {
  if (seed.is_none()) return s.scenario.seed;
  return seed_value(seed);
}

// The camera's noise in DN for the centroiders, as the centroider JSON form's "noise".
py::object noise_model(const starsim::detector::Detector& d) {
  return from_json(starsim::analysis::to_json(starsim::experiments::dn_noise_model(d.params())));
}

// A detector-chain call on an array of expected electrons (GIL released), its image to numpy.
template <class F>
auto on_electrons(const py::handle& expected_e, std::pair<int, int> origin, const F& f) {
  const auto e = to_image_d(expected_e, origin.first, origin.second, "expected_e");
  decltype(f(e)) out;
  {
    py::gil_scoped_release nogil;
    out = f(e);
  }
  return to_array(std::move(out));
}

PyScene with_stars(const PyScene& s, const py::handle& x, const py::handle& y, const py::handle& electrons) {
  const auto xs = to_vector(x, "x_px"), ys = to_vector(y, "y_px");
  std::vector<double> es = to_vector(electrons, "electrons");
  if (es.size() == 1 && xs.size() > 1) es.assign(xs.size(), es[0]);
  if (xs.size() != ys.size() || xs.size() != es.size())
    throw py::value_error("with_stars: x_px, y_px and electrons must have the same length (or one electrons value)");
  std::vector<starsim::render::StarInstance> stars;
  stars.reserve(xs.size());
  const auto& cam = s.scene->camera();
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (!std::isfinite(xs[i]) || !std::isfinite(ys[i]) || std::abs(xs[i]) > starsim::scene::kMaxPositionPx ||
        std::abs(ys[i]) > starsim::scene::kMaxPositionPx)
      throw py::value_error("with_stars: star " + std::to_string(i) + ": position must be finite, |x|, |y| <= 1e7 px");
    if (!(es[i] >= 0) || es[i] > starsim::scene::kMaxElectrons)
      throw py::value_error("with_stars: star " + std::to_string(i) + ": electrons must be 0..1e15");
    const auto fa = cam.field_angles(xs[i], ys[i]);
    auto psf = starsim::scene::build_psf(s.scenario.psf, fa.x_deg, fa.y_deg);
    const double r = starsim::render::window_radius_px(*psf, s.scene->settings());
    auto in = starsim::render::point_star(xs[i], ys[i], es[i], std::move(psf), r);
    in.id = std::int64_t(i + 1);
    in.field_x_deg = fa.x_deg;
    in.field_y_deg = fa.y_deg;
    stars.push_back(std::move(in));
  }
  PyScene out{s.scenario, std::make_shared<const starsim::render::Scene>(s.scene->with_stars(std::move(stars)))};
  return out;
}

// Detector: the detector chain on arrays.
void bind_detector(py::module_& m) {
  py::class_<starsim::detector::Detector, std::shared_ptr<starsim::detector::Detector>>(m, "Detector", R"doc(
The detector chain of docs/physics.md section 7 (EMVA 1288 linear model): fill
factor and PRNU, dark current and DSNU, shot noise, full well (clip or bloom),
read noise, ADC. Built from a scenario's [detector] (Scene.detector). Every
pixel's random numbers are keyed by (seed, frame, full-frame pixel index), so
a window gives the same values as the full frame.)doc")
      .def(
          "expose",
          [](const starsim::detector::Detector& d, const py::handle& expected_e, double exposure_s,
             std::uint64_t seed, std::uint32_t frame, std::pair<int, int> origin) {
            return on_electrons(expected_e, origin, [&](const starsim::ImageD& e) { return d.expose(e, exposure_s, seed, frame); });
          },
          py::arg("expected_e"), py::arg("exposure_s"), py::arg("seed") = 1, py::arg("frame") = 0,
          py::arg("origin") = std::pair<int, int>{0, 0},
          "The noisy DN frame (float32 of integers) of an image of expected photo-electrons per pixel (before "
          "PRNU, fill factor applied) whose pixel (0, 0) is full-frame pixel `origin`.")
      .def(
          "mean_electrons",
          [](const starsim::detector::Detector& d, const py::handle& expected_e, double exposure_s,
             std::uint64_t seed, std::pair<int, int> origin) {
            return on_electrons(expected_e, origin, [&](const starsim::ImageD& e) { return d.mean_electrons(e, exposure_s, seed); });
          },
          py::arg("expected_e"), py::arg("exposure_s"), py::arg("seed") = 1, py::arg("origin") = std::pair<int, int>{0, 0},
          "Noise-free electrons: PRNU, dark current and the full well, no noise.")
      .def(
          "noise_free_dn",
          [](const starsim::detector::Detector& d, const py::handle& expected_e, double exposure_s,
             std::uint64_t seed, std::pair<int, int> origin) {
            return on_electrons(expected_e, origin, [&](const starsim::ImageD& e) { return d.noise_free_dn(e, exposure_s, seed); });
          },
          py::arg("expected_e"), py::arg("exposure_s"), py::arg("seed") = 1, py::arg("origin") = std::pair<int, int>{0, 0},
          "The noise-free DN frame: mean_electrons then the ADC.")
      .def_property_readonly("saturation_dn", &starsim::detector::Detector::saturation_dn,
                             "Largest DN a pixel can reach (FITS SATURATE).")
      .def_property_readonly("aperture", [](const starsim::detector::Detector& d) {
            const auto a = d.aperture();
            return py::make_tuple(a.x_lo, a.x_hi, a.y_lo, a.y_hi);
          }, "Photosensitive part of a pixel (x_lo, x_hi, y_lo, y_hi) relative to its centre, px.")
      .def_property_readonly("shape", [](const starsim::detector::Detector& d) {
            return py::make_tuple(d.frame().height, d.frame().width);
          }, "(rows, columns) of the frame.")
      .def_property_readonly("noise_model", [](const starsim::detector::Detector& d) { return noise_model(d); },
                             "The camera's per-pixel noise in DN, the `noise` of a Centroider.");
}

// Scene: rendering frames and windows.
void bind_scene(py::module_& m) {
  py::class_<PyScene>(m, "Scene", R"doc(
Scene(scenario): the scenario's camera, detector, render settings and fixed
stars ([[star]]), validated as `starsim render` validates them. Rendering any
window is a pure function of (scene, window, seed, frame): frames are
bit-identical to `starsim render`'s for the same scenario and seed, for any
thread count. Frames come back as numpy arrays that own the C++ pixels (no
copy); the GIL is released while they render.)doc")
      .def(py::init([](const Source& src) {
             PyScene s{load_render(src), nullptr};
             s.scene = std::make_shared<const starsim::render::Scene>(s.scenario);
             return s;
           }),
           py::arg("scenario"))
      .def(
          "render",
          [](const PyScene& s, std::uint32_t frame, const py::handle& seed, const WindowArg& window,
             const py::handle& threads) {
            const Window w = window_of(s, window);
            const std::uint64_t sd = seed_of(s, seed);
            starsim::ImageF img(w);
            {
              ThreadLimit limit(threads);
              py::gil_scoped_release nogil;
              s.scene->render_into(img, frame, sd);
            }
            return to_array(std::move(img));
          },
          py::arg("frame") = 0, py::arg("seed") = py::none(), py::arg("window") = py::none(),
          py::arg("threads") = py::none(),
          "The noisy DN frame `frame` (float32, rows x columns) with `seed` (default: scene.seed). `window` = "
          "(x0, y0, width, height) renders only that part (the same pixel values as the full frame).")
      .def(
          "expected_electrons",
          [](const PyScene& s, const WindowArg& window) {
            const Window w = window_of(s, window);
            starsim::ImageD img;
            {
              py::gil_scoped_release nogil;
              img = s.scene->expected_electrons(w);
            }
            return to_array(std::move(img));
          },
          py::arg("window") = py::none(),
          "Expected photo-electrons per pixel (fill factor applied, before PRNU), float64: the noise-free image.")
      .def(
          "noise_free",
          [](const PyScene& s, const py::handle& seed, const WindowArg& window) {
            const Window w = window_of(s, window);
            const std::uint64_t sd = seed_of(s, seed);
            starsim::ImageF img;
            {
              py::gil_scoped_release nogil;
              img = s.scene->detector().noise_free_dn(s.scene->expected_electrons(w), s.scene->exposure_s(), sd);
            }
            return to_array(std::move(img));
          },
          py::arg("seed") = py::none(), py::arg("window") = py::none(),
          "The noise-free DN frame (fixed patterns of `seed`, no shot or read noise), float32.")
      .def("with_stars", &with_stars, py::arg("x_px"), py::arg("y_px"), py::arg("electrons"),
           "The same camera and detector with other point stars (arrays of positions in px and photo-electrons "
           "per exposure at 100% fill factor, or one electrons value for all), each with the scenario's [psf] at "
           "its field point. The fast way to move a star: the detector is not rebuilt.")
      .def(
          "psf",
          [](const PyScene& s, std::size_t i) {
            if (i >= s.scene->stars().size())
              throw py::index_error("psf: star " + std::to_string(i) + " of " + std::to_string(s.scene->stars().size()));
            return PyPsf{s.scene->stars()[i].psf, ""};
          },
          py::arg("star") = 0, "The PSF of star `star` (0-based, in scenario order) at its field point.")
      .def_property_readonly("stars", [](const PyScene& s) {
            const auto& st = s.scene->stars();
            py::array_t<std::int64_t> id{py::ssize_t(st.size())};
            std::vector<double> x, y, fx, fy, e, mag, r;
            for (std::size_t i = 0; i < st.size(); ++i) {
              const auto& in = st[i];
              id.mutable_at(py::ssize_t(i)) = in.id;
              x.push_back(in.x_px);
              y.push_back(in.y_px);
              fx.push_back(in.field_x_deg);
              fy.push_back(in.field_y_deg);
              e.push_back(in.electrons);
              mag.push_back(in.magnitude ? *in.magnitude : std::nan(""));
              r.push_back(in.flux_in_frame_e);
            }
            py::dict d;
            d["id"] = id;
            d["x_px"] = to_array(std::move(x));
            d["y_px"] = to_array(std::move(y));
            d["field_x_deg"] = to_array(std::move(fx));
            d["field_y_deg"] = to_array(std::move(fy));
            d["electrons"] = to_array(std::move(e));
            d["magnitude"] = to_array(std::move(mag));
            d["electrons_in_frame"] = to_array(std::move(r));
            return d;
          }, "The stars' truth as a dict of arrays: id, x_px, y_px (light centroid, 0-based px), field angles, "
             "electrons per exposure (100% fill), magnitude (NaN when given in electrons), electrons in the frame.")
      .def_property_readonly("warnings", [](const PyScene& s) { return s.scene->warnings(); },
                             "One line per star that is not fully rendered.")
      .def_property_readonly("detector", [](const PyScene& s) {
            return std::make_shared<starsim::detector::Detector>(s.scene->detector());
          }, "The scene's detector chain.")
      .def_property_readonly("shape", [](const PyScene& s) { return py::make_tuple(s.scene->frame().height, s.scene->frame().width); },
                             "(rows, columns) of the frame.")
      .def_property_readonly("exposure_s", [](const PyScene& s) { return s.scene->exposure_s(); }, "scene.exposure_s, s.")
      .def_property_readonly("seed", [](const PyScene& s) { return s.scenario.seed; }, "scene.seed.")
      .def_property_readonly("frames", [](const PyScene& s) { return s.scenario.frames; }, "scene.frames.")
      .def_property_readonly("noise_model", [](const PyScene& s) { return noise_model(s.scene->detector()); },
                             "The camera's per-pixel noise in DN, the `noise` of a Centroider.");
}

}  // namespace

void bind_render(py::module_& m) {
  bind_detector(m);
  bind_scene(m);
}

}  // namespace pystarsim
