#pragma once
// Conversions between Python objects and the core's types, shared by the
// binding files: numpy arrays <-> images (zero-copy out, one copy in), Python
// values <-> TOML / JSON, scenario overrides, and how a long C++ call reports
// (warnings, progress on a terminal, Ctrl-C).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "starsim/core/image.h"
#include "starsim/core/monitor.h"
#include "starsim/io/table.h"
#include "starsim/optics/psf.h"
#include "starsim/scene/overrides.h"

namespace pystarsim {
namespace py = pybind11;

// An image handed to numpy without a copy: the pixels stay in the moved-in
// Image, owned by a capsule that numpy releases with the array.
template <class T>
py::array_t<T> to_array(starsim::Image<T>&& img) {
  auto* owner = new starsim::Image<T>(std::move(img));
  py::capsule base(owner, [](void* p) { delete static_cast<starsim::Image<T>*>(p); });
  const py::ssize_t h = owner->height(), w = owner->width();
  return py::array_t<T>({h, w}, {py::ssize_t(sizeof(T)) * w, py::ssize_t(sizeof(T))}, owner->data(), base);
}
// A 1-D array that owns a moved-in vector.
py::array_t<double> to_array(std::vector<double>&& v);
py::array_t<double> to_array(const std::vector<double>& v);

// A 2-D numpy array (any real dtype) into an image with its full-frame
// origin; one copy. ValueError naming `what` unless it is 2-D.
starsim::ImageF to_image_f(const py::handle& a, int origin_x, int origin_y, const char* what);
starsim::ImageD to_image_d(const py::handle& a, int origin_x, int origin_y, const char* what);
// A 1-D float64 view or copy of a sequence.
std::vector<double> to_vector(const py::handle& a, const char* what);
std::optional<std::vector<double>> to_optional_vector(const py::handle& a, const char* what);

// A result table as a dict of columns, by name in the table's order: numpy
// int64 (Integer), float64 (Real), a list of str (Text).
py::dict table_columns(const starsim::io::Table& t);

// Python values -> TOML; messages name `source` and the key ("<dict>: key 'psf.sigma_px': ...").
// None leaves a key out (at its default).
toml::table to_toml_table(const py::handle& d, const std::string& source);
// One value as TOML text, for the override of `key` (a Python str becomes a TOML string).
std::string to_toml_value_text(const py::handle& v, const std::string& key);
py::object from_toml(const toml::node& n);

nlohmann::json to_json(const py::handle& v, int depth = 0);

// A seed keyword: a Python int in 0..2^63-1 (the range of scene.seed);
// InputError with the loader's wording otherwise, TypeError for a non-int.
std::uint64_t seed_value(const py::handle& seed);  // InputError deeper than kMaxJsonDepth
py::object from_json(const nlohmann::json& j);

// set={"psf.sigma_px": 0.5}, unset=["microstep.electrons"] -> overrides (unsets first, as the CLI).
std::vector<starsim::scene::Override> to_overrides(const py::handle& set, const py::handle& unset);

// What a long call reports: warnings gathered from any thread and issued as
// Python warnings (pystarsim.StarsimWarning) once the call returns; progress
// with rate and ETA on stderr when `progress` (default: stderr is a
// terminal); Ctrl-C checked at each progress report, which stops the C++ work
// (the driver removes its partial output) and raises KeyboardInterrupt.
class CallReport {
 public:
  CallReport(std::string command, const py::handle& progress);
  starsim::Monitor monitor();
  void finish();  // clears the progress line, issues the warnings (GIL held)
 private:
  struct State;
  std::shared_ptr<State> st_;
};

// Thrown from a progress report when Python has a pending KeyboardInterrupt.
struct Interrupted {};

// Limits TBB to `threads` workers for the scope of a call (0 / None: all cores).
class ThreadLimit {
 public:
  explicit ThreadLimit(const py::handle& threads);
  ~ThreadLimit();
 private:
  std::unique_ptr<struct ThreadLimitImpl> impl_;
};

// pystarsim.Psf: a built PSF and the [psf] keys it came from.
struct PyPsf {
  starsim::optics::PsfPtr psf;
  std::string spec;  // TOML of the [psf] keys (empty for a scene's star: see Scene.psf)
};

// Registration of each part of the module (one file each).
void bind_scenario(py::module_& m);
void bind_optics(py::module_& m);
void bind_render(py::module_& m);
void bind_analysis(py::module_& m);
void bind_experiments(py::module_& m);
void bind_bench(py::module_& m);

}  // namespace pystarsim
