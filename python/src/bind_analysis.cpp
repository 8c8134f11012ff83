// The analysis layer on numpy arrays: centroiders (one small interface),
// micro-step series (Eq. 6-8 of Hu 2017), compensation models (fit, apply,
// metrics, JSON). These depend on arrays only, so they run on real frames.
#include <pybind11/stl.h>

#include <cmath>
#include <limits>

#include "convert.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/analysis/compensation.h"
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_methods.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/analysis/compensation_metrics.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/analysis/extract.h"
#include "starsim/core/error.h"
#include "starsim/experiments/extract_run.h"

namespace pystarsim {

namespace an = starsim::analysis;

namespace {

// pybind11 holds models as shared_ptr<T>; the core shares them as shared_ptr<const T>.
using Held = std::shared_ptr<an::CompensationModel>;
Held hold(an::ModelPtr p) { return std::const_pointer_cast<an::CompensationModel>(std::move(p)); }

struct PyCentroider {
  an::CentroiderParams params;
  std::shared_ptr<const an::Centroider> c;
};

PyCentroider make_centroider(const nlohmann::json& j) {
  PyCentroider out;
  out.params = an::centroider_params_from_json(j);
  out.c = an::make_centroider(out.params);
  return out;
}

starsim::Window roi_of(const starsim::ImageF& img, const py::handle& roi) {
  if (roi.is_none()) return img.window();
  const auto t = roi.cast<std::tuple<int, int, int, int>>();
  return {std::get<0>(t), std::get<1>(t), std::get<2>(t), std::get<3>(t)};
}

std::vector<an::AxisSeries> series_list(const py::handle& runs) {
  std::vector<an::AxisSeries> out;
  if (py::isinstance<an::AxisSeries>(runs)) {
    out.push_back(runs.cast<an::AxisSeries>());
    return out;
  }
  for (const py::handle& r : runs) out.push_back(r.cast<an::AxisSeries>());
  return out;
}

an::Axis axis_of(const std::string& a) { return an::axis_from_name(a.c_str()); }

py::object array_or_none(const std::vector<double>& v) {
  if (v.empty()) return py::none();
  return to_array(v);
}

// A position model corrects one coordinate: along - e(frac(along), frac(across)).
py::array_t<double> correct_arrays(const an::CompensationModel& m, const py::handle& along, const py::handle& across) {
  const auto a = to_vector(along, "along");
  std::vector<double> c = across.is_none() ? std::vector<double>(a.size(), 0.0) : to_vector(across, "across");
  if (m.uses_across() && across.is_none()) throw py::value_error("correct: this 2-D model needs `across`");
  if (c.size() != a.size()) throw py::value_error("correct: along and across must have the same length");
  std::vector<double> out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = an::correct(m, a[i], c[i]);
  return to_array(std::move(out));
}

std::vector<an::Point2> points_of(const py::handle& x, const py::handle& y) {
  const auto xs = to_vector(x, "x"), ys = to_vector(y, "y");
  if (xs.size() != ys.size()) throw py::value_error("x and y must have the same length");
  std::vector<an::Point2> p(xs.size());
  for (std::size_t i = 0; i < xs.size(); ++i) p[i] = {xs[i], ys[i]};
  return p;
}

py::tuple points_out(const std::vector<an::Point2>& p) {
  std::vector<double> x(p.size()), y(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) x[i] = p[i].x, y[i] = p[i].y;
  return py::make_tuple(to_array(std::move(x)), to_array(std::move(y)));
}

// Figures of merit as dicts of floats: the JSON form's null (NaN) back to NaN.
py::object metrics_dict(const an::RunMetrics& r) {
  py::dict out = from_json(an::to_json(r));
  for (auto group : out) {
    py::dict g = py::reinterpret_borrow<py::dict>(group.second);
    for (auto kv : g)
      if (kv.second.is_none()) g[kv.first] = py::float_(std::nan(""));
  }
  return out;
}

nlohmann::json json_arg(const py::handle& h, const char* source) {
  if (py::isinstance<py::str>(h)) return an::parse_json_text(h.cast<std::string>(), source);
  return to_json(h);
}

// Centroid and Centroider.
void bind_centroids(py::module_& m) {
  py::class_<an::Centroid>(m, "Centroid", "A star's measured position: full-frame pixels, 0-based, pixel (i, j) "
                                          "centred at (i, j).")
      .def_readonly("x", &an::Centroid::x, "Column, px.")
      .def_readonly("y", &an::Centroid::y, "Row, px.")
      .def_readonly("flux", &an::Centroid::flux, "DN; what it measures is stated by each method.")
      .def_readonly("sigma_x", &an::Centroid::sigma_x, "1-sigma uncertainty of x from the noise model, px.")
      .def_readonly("sigma_y", &an::Centroid::sigma_y, "1-sigma uncertainty of y, px.")
      .def_readonly("npix", &an::Centroid::npix, "Pixels that entered the estimate.")
      .def_readonly("iterations", &an::Centroid::iterations, "Iterations done (iterative methods).")
      .def_readonly("flags", &an::Centroid::flags, "Error bits in the low byte, warnings above (describe()).")
      .def_property_readonly("ok", &an::Centroid::ok, "No error flag.")
      .def_property_readonly("roi", [](const an::Centroid& c) { return py::make_tuple(c.roi.x0, c.roi.y0, c.roi.width, c.roi.height); },
                             "The pixels used, (x0, y0, width, height).")
      .def("describe", [](const an::Centroid& c) { return an::describe_centroid_flags(c.flags); },
           "The flags as text ('ok', 'no pixel above threshold, ROI clipped').")
      .def("__repr__", [](const an::Centroid& c) {
        char b[160];
        std::snprintf(b, sizeof b, "Centroid(x=%.6f, y=%.6f, flux=%.6g, %s)", c.x, c.y, c.flux,
                      an::describe_centroid_flags(c.flags).c_str());
        return std::string(b);
      });

  py::class_<PyCentroider>(m, "Centroider", R"doc(
A star-position estimator: threshold_cog, cog, squared_cog, windowed_cog or
gauss_fit, with its parameters as keyword arguments (the keys of the
centroider JSON form, e.g. Centroider('threshold_cog', threshold_dn=40,
noise=scene.noise_model)). Unknown keys and values out of range raise
pystarsim.ParamError naming the key. Immutable and thread-safe.)doc")
      .def(py::init([](const std::string& method, const py::kwargs& kw) {
             nlohmann::json j = to_json(kw);
             j["method"] = method;
             return make_centroider(j);
           }),
           py::arg("method") = "gauss_fit")
      .def_static(
          "from_json", [](const py::handle& j) { return make_centroider(json_arg(j, "<centroider>")); }, py::arg("json"),
          "From the JSON form (text or dict), e.g. a compensation model's 'centroider' field.")
      .def_property_readonly("method", [](const PyCentroider& c) { return an::method_name(c.params); }, "The method name.")
      .def_property_readonly("params", [](const PyCentroider& c) { return from_json(an::to_json(c.params)); },
                             "Every parameter, defaults included, as the JSON form.")
      .def(
          "centroid",
          [](const PyCentroider& c, const py::handle& image, const py::handle& roi, std::pair<int, int> origin) {
            const starsim::ImageF img = to_image_f(image, origin.first, origin.second, "image");
            return c.c->compute(img, roi_of(img, roi));
          },
          py::arg("image"), py::arg("roi") = py::none(), py::arg("origin") = std::pair<int, int>{0, 0},
          "The star in `roi` = (x0, y0, width, height), full-frame px (default: the whole image), of a 2-D image "
          "(DN) whose pixel (0, 0) is full-frame pixel `origin` = (x0, y0). Bad data never raise: see .ok / "
          ".describe().")
      .def(
          "centroid_many",
          [](const PyCentroider& c, const py::handle& image, const py::handle& rois, std::pair<int, int> origin) {
            const starsim::ImageF img = to_image_f(image, origin.first, origin.second, "image");
            auto r = py::array_t<int, py::array::c_style | py::array::forcecast>::ensure(rois);
            if (!r || r.ndim() != 2 || r.shape(1) != 4) throw py::value_error("rois: expected an (n, 4) array of (x0, y0, width, height)");
            const std::size_t n = std::size_t(r.shape(0));
            std::vector<an::Centroid> out(n);
            const int* p = r.data();
            {
              py::gil_scoped_release nogil;
              for (std::size_t i = 0; i < n; ++i) out[i] = c.c->compute(img, {p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]});
            }
            std::vector<double> x(n), y(n), f(n), sx(n), sy(n);
            py::array_t<std::uint32_t> flags{py::ssize_t(n)};
            for (std::size_t i = 0; i < n; ++i) {
              x[i] = out[i].x, y[i] = out[i].y, f[i] = out[i].flux, sx[i] = out[i].sigma_x, sy[i] = out[i].sigma_y;
              flags.mutable_at(py::ssize_t(i)) = out[i].flags;
            }
            py::dict d;
            d["x"] = to_array(std::move(x));
            d["y"] = to_array(std::move(y));
            d["flux"] = to_array(std::move(f));
            d["sigma_x"] = to_array(std::move(sx));
            d["sigma_y"] = to_array(std::move(sy));
            d["flags"] = flags;
            return d;
          },
          py::arg("image"), py::arg("rois"), py::arg("origin") = std::pair<int, int>{0, 0},
          "Many stars of one image (GIL released): rois is an (n, 4) array; a dict of arrays x, y, flux, "
          "sigma_x, sigma_y, flags.")
      .def("__repr__", [](const PyCentroider& c) { return "Centroider(" + an::to_json(c.params).dump() + ")"; });
}

// extract() and square_window().
void bind_extraction(py::module_& m) {
  m.def(
      "extract",
      [](const py::handle& image, const py::handle& centroider, double k_sigma, const py::handle& threshold_dn,
         double filter_fwhm_px, int box_px, int filter_boxes, int min_area_px, int max_area_px, int deblend_nthresh,
         double deblend_mincont, int roi_margin_px, double gain_e_per_dn, double saturation_dn,
         std::pair<int, int> origin) {
        an::ExtractParams p;
        if (!centroider.is_none()) p.centroider = centroider.cast<const PyCentroider&>().params;
        p.k_sigma = k_sigma;
        if (!threshold_dn.is_none()) {
          p.threshold_mode = an::ThresholdMode::Fixed;
          p.threshold_dn = threshold_dn.cast<double>();
        }
        p.filter_fwhm_px = filter_fwhm_px;
        p.background.box_px = box_px;
        p.background.filter_boxes = filter_boxes;
        p.min_area_px = min_area_px;
        p.max_area_px = max_area_px;
        p.deblend.nthresh = deblend_nthresh;
        p.deblend.min_cont = deblend_mincont;
        p.roi_margin_px = roi_margin_px;
        p.gain_e_per_dn = gain_e_per_dn;
        p.saturation_dn = saturation_dn;
        p.validate();
        const starsim::ImageF img = to_image_f(image, origin.first, origin.second, "image");
        an::Extraction x;
        {
          py::gil_scoped_release nogil;
          x = an::extract(img, p);
        }
        return table_columns(starsim::experiments::source_table(x.sources));
      },
      py::arg("image"), py::arg("centroider") = py::none(), py::arg("k_sigma") = 3.0,
      py::arg("threshold_dn") = py::none(), py::arg("filter_fwhm_px") = 2.0, py::arg("box_px") = 64,
      py::arg("filter_boxes") = 3, py::arg("min_area_px") = 5, py::arg("max_area_px") = 0,
      py::arg("deblend_nthresh") = 32, py::arg("deblend_mincont") = 0.005, py::arg("roi_margin_px") = 2,
      py::arg("gain_e_per_dn") = std::nan(""), py::arg("saturation_dn") = std::numeric_limits<double>::infinity(),
      py::arg("origin") = std::pair<int, int>{0, 0},
      "Source extraction from a whole frame, as `starsim extract` (GIL released): mesh background, detection "
      "filter, k_sigma x rms (or a fixed threshold_dn above the background), 8-connected blobs, deblending, "
      "one centroid per source (default a Gaussian fit) with its uncertainty (give gain_e_per_dn for the "
      "stars' shot noise). The sources, brightest first, as a dict of arrays: every column of `starsim extract`'s "
      "STEM.sources.csv, in its order (id, x, y, sigma_x, sigma_y, x_iso, ..., flags, centroid_flags, flags_text); "
      "flags: 1 saturated, 2 frame edge, 4 deblended, 8 neighbour masked, 16 centroid failed.");

  m.def("square_window", [](int px, int py_, int half) {
        const auto w = an::square_window(px, py_, half);
        return py::make_tuple(w.x0, w.y0, w.width, w.height);
      }, py::arg("px"), py::arg("py"), py::arg("half_width_px"),
      "The ROI (x0, y0, width, height) of side 2 half_width_px + 1 centred on pixel (px, py).");
}

// Series, analyse() and subpixel().
void bind_series(py::module_& m) {
  py::class_<an::AxisSeries>(m, "Series", R"doc(
One micro-step run along one axis, analysed (Eq. 6-8 of Hu 2017): positions
x_i, sub-pixel coordinates UX_i = x_i - floor(x_i), steps dx_i = x_{i+1} - x_i
and pixel-frequency errors DX_i = dx_i - mean(dx). Step i is paired with the
UX of its start (step_ux). Built by analyse().)doc")
      .def_property_readonly("axis", [](const an::AxisSeries& s) { return an::axis_name(s.axis); }, "x or y.")
      .def_property_readonly("x", [](const an::AxisSeries& s) { return to_array(s.x); }, "Positions x_0..x_n, px.")
      .def_property_readonly("ux", [](const an::AxisSeries& s) { return to_array(s.ux); }, "Sub-pixel coordinates UX_i = x_i - floor(x_i) (Eq. 8), n+1 values.")
      .def_property_readonly("step_ux", [](const an::AxisSeries& s) {
            return to_array(std::vector<double>(s.ux.begin(), s.ux.begin() + std::ptrdiff_t(s.dx.size())));
          }, "UX of each step's start (the seed's abscissa for DX).")
      .def_property_readonly("dx", [](const an::AxisSeries& s) { return to_array(s.dx); }, "Steps dx_i = x_{i+1} - x_i (Eq. 6), px.")
      .def_property_readonly("DX", [](const an::AxisSeries& s) { return to_array(s.DX); }, "Pixel-frequency errors DX_i = dx_i - mean(dx) (Eq. 7), px.")
      .def_readonly("mean_dx", &an::AxisSeries::mean_dx, "The measured step, px.")
      .def_property_readonly("truth", [](const an::AxisSeries& s) { return array_or_none(s.truth); }, "True positions, or None.")
      .def_property_readonly("error", [](const an::AxisSeries& s) { return array_or_none(s.error); },
                             "x - truth, or None.")
      .def_property_readonly("std_error", [](const an::AxisSeries& s) { return array_or_none(s.std_error); }, "Standard errors of the positions, or None.")
      .def_property_readonly("across", [](const an::AxisSeries& s) { return array_or_none(s.across); }, "The other coordinate of each centroid, or None.")
      .def_property_readonly("uv", [](const an::AxisSeries& s) { return array_or_none(s.uv); }, "Sub-pixel coordinates of `across`, or None.")
      .def("__len__", [](const an::AxisSeries& s) { return s.positions(); })
      .def("__repr__", [](const an::AxisSeries& s) {
        return "Series(axis=" + std::string(an::axis_name(s.axis)) + ", positions=" + std::to_string(s.positions()) + ")";
      });

  m.def(
      "analyse",
      [](const py::handle& position, const py::handle& truth, const py::handle& std_error, const py::handle& across,
         const std::string& axis) {
        an::AxisRun r;
        r.axis = axis_of(axis);
        r.position = to_vector(position, "position");
        if (auto t = to_optional_vector(truth, "truth")) r.truth = *t;
        if (auto e = to_optional_vector(std_error, "std_error")) r.std_error = *e;
        if (auto a = to_optional_vector(across, "across")) r.across = *a;
        return an::analyse(r);
      },
      py::arg("position"), py::arg("truth") = py::none(), py::arg("std_error") = py::none(),
      py::arg("across") = py::none(), py::arg("axis") = "x",
      "Analyse a micro-step run: per-position mean centroids along `axis` (px, at least 3), optional truth, "
      "standard errors and the across coordinate. ParamError on bad data.");
  m.def("subpixel", py::vectorize(&an::subpixel), py::arg("x"), "u = x - floor(x) in [0, 1) (Eq. 8 of Hu 2017).");
}

// Model and CorrectionSet.
void bind_models(py::module_& m) {
  py::class_<an::CompensationModel, Held>(m, "Model", R"doc(
A fitted pixel-frequency error model. Step domain: evaluate(u) predicts DX of a
step starting at sub-pixel u (the seed's Eq. 10). Position domain:
evaluate(u, v) is the bias of a centroid at measured sub-pixel (u, v) and
correct() removes it. Immutable; JSON round trips are bit-identical.)doc")
      .def_property_readonly("method", &an::CompensationModel::method, "polynomial, sine, fourier, integrated or fourier2d.")
      .def_property_readonly("domain", [](const an::CompensationModel& c) { return an::domain_name(c.domain()); }, "step or position.")
      .def_property_readonly("axis", [](const an::CompensationModel& c) { return an::axis_name(c.axis()); }, "x or y.")
      .def_property_readonly("uses_across", &an::CompensationModel::uses_across, "Whether evaluate() depends on v (2-D models).")
      .def_property_readonly("stats", [](const an::CompensationModel& c) { return from_json(an::to_json(c)["stats"]); },
                             "Fit statistics: points, coefficients, runs, rank, rms_residual, condition, u range, step_px.")
      .def_property_readonly("parameters", [](const an::CompensationModel& c) { return from_json(c.parameters_json()); },
                             "Method fields: basis, coefficients, ...")
      .def(
          "evaluate",
          [](const an::CompensationModel& c, py::array_t<double> u, py::array_t<double> v) {
            return py::vectorize([&c](double a, double b) { return c.evaluate(a, b); })(u, v);
          },
          py::arg("u"), py::arg("v") = 0.0, "The model at sub-pixel u (and v), arrays broadcast; px.")
      .def("correct", &correct_arrays, py::arg("along"), py::arg("across") = py::none(),
           "Position domain: corrected coordinates along - e(frac(along), frac(across)), px.")
      .def(
          "metrics", [](const an::CompensationModel& c, const an::AxisSeries& s) { return metrics_dict(an::evaluate(c, s)); },
          py::arg("series"),
          "Figures of merit on a run: step (std_before, std_after, improvement; Eq. 11 of Hu 2017) and position "
          "(rms, mean, max |e| before/after, with truth).")
      .def(
          "to_json", [](const an::CompensationModel& c) { return an::to_json(c).dump(2); },
          "The model file's JSON text (what `starsim compensate` reads).")
      .def_static(
          "from_json", [](const py::handle& j) { return hold(an::model_from_json(json_arg(j, "<model>")).model); },
          py::arg("json"), "A model from its JSON (text or dict).")
      .def_static(
          "load", [](const std::string& path) { return hold(an::model_from_json(an::load_json_file(path)).model); },
          py::arg("path"), "A model JSON file (e.g. starsim microstep's models/x_polynomial.json).")
      .def("__repr__", [](const an::CompensationModel& c) {
        return "Model(" + c.method() + ", axis=" + an::axis_name(c.axis()) + ", domain=" + an::domain_name(c.domain()) + ")";
      });

  py::class_<an::CorrectionSet>(m, "CorrectionSet", "Position models for x and y (either may be None): what "
                                                    "`starsim compensate` and `starsim extract --model` apply.")
      .def(py::init([](Held x, Held y) {
             an::CorrectionSet s{std::move(x), std::move(y)};
             s.validate();
             return s;
           }),
           py::arg("x") = nullptr, py::arg("y") = nullptr)
      .def_property_readonly("x", [](const an::CorrectionSet& s) { return hold(s.x); }, "The x-axis position model, or None.")
      .def_property_readonly("y", [](const an::CorrectionSet& s) { return hold(s.y); }, "The y-axis position model, or None.")
      .def_static(
          "load", [](const std::string& path) { return an::correction_set_from_json(an::load_json_file(path)).set; },
          py::arg("path"), "A correction set JSON, or a single position model's (it corrects its own axis).")
      .def("to_json", [](const an::CorrectionSet& s) { return an::to_json(s).dump(2); })
      .def(
          "apply",
          [](const an::CorrectionSet& s, const py::handle& x, const py::handle& y) {
            return points_out(an::compensate(s, points_of(x, y)));
          },
          py::arg("x"), py::arg("y"),
          "Corrected centroids (x', y'): x' = x - e_x(frac x, frac y), y' = y - e_y(frac y, frac x).");
}

// The fits, the methods table and the metrics.
void bind_fits(py::module_& m) {
  m.def(
      "fit_step_model",
      [](const py::handle& runs, const std::string& method, int order, int harmonics, bool weighted) {
        an::SeriesFitParams p{method, order, harmonics, weighted};
        auto s = series_list(runs);
        return hold(an::fit_step_model(std::span<const an::AxisSeries>(s), p));
      },
      py::arg("runs"), py::arg("method") = "polynomial", py::arg("order") = 7, py::arg("harmonics") = 3,
      py::arg("weighted") = false,
      "Step domain, the seed's Eq. 10: DX_i against UX_i, pooled over one Series or a list. method polynomial "
      "(degree `order`, 7 in the seed), sine (Wei 2013) or fourier (`harmonics`).");
  m.def(
      "fit_position_model",
      [](const py::handle& runs, const std::string& method, int order, int harmonics, bool weighted) {
        an::SeriesFitParams p{method, order, harmonics, weighted};
        auto s = series_list(runs);
        return hold(an::fit_position_model(std::span<const an::AxisSeries>(s), p));
      },
      py::arg("runs"), py::arg("method") = "polynomial", py::arg("order") = 7, py::arg("harmonics") = 3,
      py::arg("weighted") = false,
      "Position domain: e_i = x_i - true_i against UX_i of the measured centroid (runs need truth).");
  m.def(
      "integrate_step_model",
      [](Held step, const std::string& form, const std::string& constant,
         double step_px, int table_size, const an::AxisSeries* calibration) {
        auto series = std::dynamic_pointer_cast<const an::SeriesModel>(step);
        if (!series) throw starsim::ParamError("model", "must be a step-domain series model (polynomial, sine, fourier)");
        an::IntegrationParams p{form, constant, step_px, table_size};
        return hold(an::integrate_step_model(series, p, calibration));
      },
      py::arg("step_model"), py::arg("form") = "measured", py::arg("constant") = "zero_mean", py::arg("step_px") = 0.0,
      py::arg("table_size") = 4096, py::arg("calibration") = nullptr,
      "A position model from a step-domain model by integrating it over the step (constant 'zero_mean', or "
      "'calibration' from a Series with truth).");
  m.def(
      "fit_fourier2d",
      [](const py::handle& runs, int hu, int hv, bool weighted) {
        an::Fourier2dParams p{hu, hv, weighted};
        auto s = series_list(runs);
        return hold(an::fit_fourier2d(std::span<const an::AxisSeries>(s), p));
      },
      py::arg("runs"), py::arg("harmonics_u") = 3, py::arg("harmonics_v") = 1, py::arg("weighted") = false,
      "Position domain, 2-D: a tensor Fourier series in (UX, UY) (runs need truth and across).");
  m.def(
      "compensation_methods",
      [] {
        py::list l;
        for (const auto& c : an::compensation_methods()) {
          py::dict d;
          d["name"] = std::string(c.name);
          d["domain"] = c.domain == an::CompensationDomain::Step ? "step" : "position";
          d["metric"] = std::string(c.metric());
          d["field_grid"] = c.field_grid;
          l.append(d);
        }
        return l;
      },
      "The compensation methods starsim fits, in report order: name, domain ('step': corrects the steps DX; "
      "'position': corrects each centroid), the metric that judges it (std_dx or sigma_error) and whether the "
      "field grid fits it per cell.");
  m.def(
      "uncorrected_metrics", [](const an::AxisSeries& s) { return metrics_dict(an::uncorrected_metrics(s)); },
      py::arg("series"), "std(DX), and the position errors when the run has truth.");
  m.def(
      "s_curve_amplitude",
      [](const py::handle& u, const py::handle& e) {
        const auto uu = to_vector(u, "u"), ee = to_vector(e, "e");
        if (uu.size() != ee.size()) throw py::value_error("u and e must have the same length");
        return an::s_curve_amplitude(uu, ee);
      },
      py::arg("u"), py::arg("e"), "Amplitude of the S-curve's fundamental: the fit e = a0 + a1 sin 2 pi u + b1 cos 2 pi u.");
}

}  // namespace

void bind_analysis(py::module_& m) {
  bind_centroids(m);
  bind_extraction(m);
  bind_series(m);
  bind_models(m);
  bind_fits(m);
}

}  // namespace pystarsim
