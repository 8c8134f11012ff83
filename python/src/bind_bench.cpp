// pystarsim._core._bench: the C++ side of bench/bench_python.py. Each loop
// times the plain C++ call that a Python method wraps, in the same process,
// so the benchmark's ratio is the binding's overhead alone.
#include <chrono>

#include "convert.h"
#include "scenario_source.h"
#include "starsim/analysis/centroid_factory.h"
#include "starsim/render/scene.h"

namespace pystarsim {

void bind_bench(py::module_& m) {
  auto b = m.def_submodule("_bench", "C++ reference loops for bench/bench_python.py (seconds per call).");
  b.def(
      "centroid_seconds",
      [](const std::string& method_json, const py::handle& image, int calls) {
        const auto params = starsim::analysis::centroider_params_from_json(nlohmann::json::parse(method_json));
        const auto c = starsim::analysis::make_centroider(params);
        const starsim::ImageF img = to_image_f(image, 0, 0, "image");
        py::gil_scoped_release nogil;
        double sink = 0;
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < calls; ++i) sink += c->compute(img, img.window()).x;
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (sink == 12345.678) std::puts("");  // keeps the loop
        return s / calls;
      },
      py::arg("method_json"), py::arg("image"), py::arg("calls"),
      "Seconds per Centroider::compute on a prebuilt image (no conversion).");
  b.def(
      "render_seconds",
      [](const Source& src, int calls) {
        const auto scn = load_render(src);
        const starsim::render::Scene scene(scn);
        py::gil_scoped_release nogil;
        double total = 0;
        for (int i = 0; i < calls; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          starsim::ImageF img(scene.frame());  // as Scene.render: a new image per frame
          scene.render_into(img, std::uint32_t(i), scn.seed);
          total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
        return total / calls;
      },
      py::arg("scenario"), py::arg("calls"), "Seconds per full-frame Scene::render_into in C++.");
}

}  // namespace pystarsim
