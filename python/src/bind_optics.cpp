// pystarsim.Psf: any PSF model of the scenario format ([psf] keys), at a
// field point, evaluated on numpy arrays.
#include <pybind11/stl.h>

#include "convert.h"
#include "scenario_source.h"
#include "starsim/core/error.h"
#include "starsim/scene/scenario.h"

namespace pystarsim {

namespace {

// The [psf] table of a scenario built from `spec` (a dict of [psf] keys or
// their TOML text), parsed by the scenario loader: the same keys and checks.
starsim::scene::PsfSpec parse_psf_spec(const py::handle& spec, const py::handle& camera_keys, std::string& toml_text) {
  std::string body;
  if (py::isinstance<py::str>(spec)) {
    body = spec.cast<std::string>();
  } else {
    toml::table psf = to_toml_table(spec, "<psf>");
    body = starsim::scene::to_toml_text(psf);
  }
  toml_text = body;
  while (toml_text.rfind("#", 0) == 0) toml_text.erase(0, toml_text.find('\n') == std::string::npos ? toml_text.size() : toml_text.find('\n') + 1);
  // The keys as a [psf] table of an otherwise empty scenario: [psf.field] and
  // [psf.quadrature] sub-tables keep their names.
  toml::table psf_table;
  try {
    psf_table = toml::parse(body, std::string_view("<psf>"));
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw starsim::InputError("<psf>:" + std::to_string(b.line) + ": " + std::string(e.description()));
  }
  toml::table doc, camera;
  if (camera_keys.is_none()) camera.insert("fov_x_deg", 10.0);  // a camera is needed; the field point is given
  else camera = to_toml_table(camera_keys, "<psf>");
  doc.insert("camera", std::move(camera));
  doc.insert("psf", std::move(psf_table));
  const auto s = starsim::scene::parse_scenario(starsim::scene::to_toml_text(doc), "<psf>", ".");
  return s.psf;
}

}  // namespace

void bind_optics(py::module_& m) {
  py::class_<PyPsf>(m, "Psf", R"doc(
A point-spread function: a normalised surface density on the focal plane in
pixel units, centred on the star's light centroid (docs/physics.md).

Psf(spec, field_x_deg=0, field_y_deg=0): `spec` is the [psf] table of a
scenario, as a dict ({'model': 'airy', 'wavelength_nm': 600, ...}) or TOML
text; its [psf.field] dependence is evaluated at the field point. Diffraction
models need the pixel size: camera={'pixel_pitch_um': 5.5, 'focal_length_mm':
50} (the scenario's [camera] keys). Scene.psf() gives the PSF of a scene's
star. Immutable.)doc")
      .def(py::init([](const py::handle& spec, double fx, double fy, const py::handle& camera) {
             PyPsf p;
             const auto s = parse_psf_spec(spec, camera, p.spec);
             p.psf = starsim::scene::build_psf(s, fx, fy);
             return p;
           }),
           py::arg("spec"), py::arg("field_x_deg") = 0.0, py::arg("field_y_deg") = 0.0, py::arg("camera") = py::none())
      .def(
          "density",
          [](const PyPsf& p, py::array_t<double> dx, py::array_t<double> dy) {
            auto f = py::vectorize([&p](double x, double y) { return p.psf->density(x, y); });
            return f(dx, dy);
          },
          py::arg("dx"), py::arg("dy"),
          "Surface density per unit flux (1/px^2) at offsets (dx, dy) px from the centre (arrays broadcast).")
      .def(
          "integrate",
          [](const PyPsf& p, double x0, double x1, double y0, double y1) {
            return p.psf->integrate({x0, x1, y0, y1});
          },
          py::arg("x0"), py::arg("x1"), py::arg("y0"), py::arg("y1"),
          "Fraction of the flux in the rectangle [x0, x1] x [y0, y1] px relative to the centre.")
      .def(
          "radius", [](const PyPsf& p, double eps) { return p.psf->radius(eps); }, py::arg("eps") = 1e-9,
          "Half-width (px) of the square outside which at most `eps` of the flux falls (a window-size hint).")
      .def(
          "pixels",
          [](const PyPsf& p, double cx, double cy, std::pair<int, int> shape, std::pair<int, int> origin,
             std::tuple<double, double, double, double> aperture) {
            const auto [h, w] = shape;
            if (h < 0 || w < 0 || double(h) * double(w) > 1e9)
              throw py::value_error("pixels: shape must be (rows, columns) >= 0 and at most 1e9 pixels");
            starsim::optics::PixelAperture ap{std::get<0>(aperture), std::get<1>(aperture), std::get<2>(aperture),
                                              std::get<3>(aperture)};
            if (!(ap.x_lo < ap.x_hi && ap.y_lo < ap.y_hi && ap.x_lo >= -0.5 && ap.x_hi <= 0.5 && ap.y_lo >= -0.5 &&
                  ap.y_hi <= 0.5))
              throw py::value_error("pixels: aperture (x_lo, x_hi, y_lo, y_hi) must lie in [-0.5, 0.5] with lo < hi");
            starsim::ImageD img(w, h, 0.0, origin.first, origin.second);
            {
              py::gil_scoped_release nogil;
              p.psf->integrate_grid(cx, cy, ap, origin.first, origin.second, w, h, img.data());
            }
            return to_array(std::move(img));
          },
          py::arg("cx"), py::arg("cy"), py::arg("shape"), py::arg("origin") = std::pair<int, int>{0, 0},
          py::arg("aperture") = std::tuple<double, double, double, double>{-0.5, 0.5, -0.5, 0.5},
          "Flux fraction on the photosensitive area of each pixel of a (rows, columns) window whose pixel (0, 0) "
          "is full-frame pixel `origin` = (x0, y0), for a star at (cx, cy) px: exact pixel integration. "
          "`aperture` is the photosensitive part of a pixel relative to its centre (fill factor).")
      .def_property_readonly("spec", [](const PyPsf& p) { return p.spec; }, "The [psf] keys as TOML.")
      .def("__repr__", [](const PyPsf& p) { return "Psf(" + p.spec.substr(0, 60) + ")"; });
}

}  // namespace pystarsim
