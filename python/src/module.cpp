// pystarsim._core: the C++ core as a Python extension (pybind11). The
// pure-Python package (pystarsim/__init__.py) re-exports it and adds the
// table conversions; the API reference is pystarsim/_core.pyi.
#include <pybind11/pybind11.h>

#include "convert.h"
#include "starsim/core/error.h"
#include "starsim/core/memory_hook.h"
#include "starsim/io/frames.h"

#ifndef STARSIM_VERSION
#define STARSIM_VERSION "unknown"
#endif

namespace py = pybind11;
namespace {
struct WarningTag {};  // names the Python warning category only
}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "starsim's C++ core: scenarios, PSFs, the detector chain, rendering, centroiders, compensation "
            "models and the experiment drivers, on numpy arrays.";
  m.attr("__version__") = STARSIM_VERSION;

  // Errors: the command line's one-line messages ("FILE:LINE: key 'k': reason").
  static py::exception<starsim::InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<starsim::ParamError> param_error(m, "ParamError", PyExc_ValueError);
  static py::exception<starsim::OutputError> output_error(m, "OutputError", PyExc_OSError);
  input_error.doc() = "Bad input: a malformed scenario, an unknown key, a value out of range, a missing file. "
                      "The message names the file (or <string>, <dict>), the line and the key.";
  param_error.doc() = "A model parameter out of range; `key` names the parameter.";
  output_error.doc() = "A result could not be written (disk full, permissions); the message names the file.";
  static py::exception<WarningTag> warning(m, "StarsimWarning", PyExc_UserWarning);
  warning.doc() = "Input accepted but not rendered as asked (a star off the frame, a window capped, ...).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const pystarsim::Interrupted&) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
    } catch (const starsim::ParamError& e) {
      py::object exc = static_cast<py::object&>(param_error)(py::str(e.what()));
      exc.attr("key") = e.key();
      exc.attr("reason") = e.reason();
      PyErr_SetObject(param_error.ptr(), exc.ptr());
    } catch (const starsim::InputError& e) {
      input_error(e.what());
    } catch (const starsim::OutputError& e) {
      output_error(e.what());
    }
  });

  // Rendering to EXR loads the image plugin; load it before the first memory
  // check, as the command line does, so the check counts its libraries.
  starsim::set_before_memory_check([] { starsim::io::preload_image_plugin(); });

  pystarsim::bind_scenario(m);
  pystarsim::bind_optics(m);
  pystarsim::bind_render(m);
  pystarsim::bind_analysis(m);
  pystarsim::bind_experiments(m);
  pystarsim::bind_bench(m);
}
