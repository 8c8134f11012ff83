// pystarsim.Scenario: a scenario's TOML text from a string, a file, a dict or
// an embedded default, with overrides; parsed by each command's own loader.
#include <filesystem>

#include "convert.h"
#include "scenario_source.h"
#include "starsim/attitude/attitude_mc.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"
#include "starsim/starmap/starmap.h"
#include "starsim/study/fieldgrid.h"

namespace pystarsim {

namespace {

const std::string& default_text(const std::string& command) {
  if (command == "render") return starsim::scene::default_scenario_text();
  if (command == "microstep") return starsim::experiments::default_microstep_scenario_text();
  if (command == "fieldgrid") return starsim::study::default_fieldgrid_scenario_text();
  if (command == "starmap") return starsim::starmap::default_starmap_scenario_text();
  if (command == "attitude") return starsim::attitude::default_attitude_mc_scenario_text();
  throw py::value_error("Scenario.default: '" + command +
                        "' has no embedded scenario (render, microstep, fieldgrid, starmap, attitude)");
}

Source with_overrides(const Source& s, const py::handle& set, const py::handle& unset) {
  Source out = s;
  for (auto& o : to_overrides(set, unset)) out.overrides.push_back(std::move(o));
  return out;
}

bool is_default(const Source& s, const char* command) {
  return s.origin == Source::Origin::Default && s.command == command;
}

}  // namespace

Source scenario_default(const std::string& command) {
  Source s;
  s.origin = Source::Origin::Default;
  s.text = default_text(command);
  s.name = "<default>";
  s.command = command;
  return s;
}

starsim::scene::Scenario load_render(const Source& s) {
  namespace sc = starsim::scene;
  if (is_default(s, "render")) return sc::default_scenario(s.overrides);
  if (s.origin == Source::Origin::File) return sc::load_scenario(s.path, s.overrides);
  return sc::parse_scenario(s.text, s.name, s.base_dir, s.overrides);
}
starsim::experiments::MicrostepScenario load_microstep(const Source& s) {
  namespace ex = starsim::experiments;
  if (is_default(s, "microstep")) return ex::default_microstep_scenario(s.overrides);
  if (s.origin == Source::Origin::File) return ex::load_microstep_scenario(s.path, s.overrides);
  return ex::parse_microstep_scenario(s.text, s.name, s.base_dir, s.overrides);
}
starsim::study::FieldGridScenario load_fieldgrid(const Source& s) {
  namespace st = starsim::study;
  if (is_default(s, "fieldgrid")) return st::default_fieldgrid_scenario(s.overrides);
  if (s.origin == Source::Origin::File) return st::load_fieldgrid_scenario(s.path, s.overrides);
  return st::parse_fieldgrid_scenario(s.text, s.name, s.base_dir, s.overrides);
}
starsim::starmap::StarmapScenario load_starmap(const Source& s) {
  namespace sm = starsim::starmap;
  if (is_default(s, "starmap")) return sm::default_starmap_scenario(s.overrides);
  if (s.origin == Source::Origin::File) return sm::load_starmap_scenario(s.path, s.overrides);
  return sm::parse_starmap_scenario(s.text, s.name, s.base_dir, s.overrides);
}
starsim::attitude::AttitudeMcScenario load_attitude(const Source& s) {
  namespace at = starsim::attitude;
  if (is_default(s, "attitude")) return at::default_attitude_mc_scenario(s.overrides);
  if (s.origin == Source::Origin::File) return at::load_attitude_mc_scenario(s.path, s.overrides);
  return at::parse_attitude_mc_scenario(s.text, s.name, s.base_dir, s.overrides);
}
starsim::calibrate::CalibrationSpec load_calibrate(const Source& s) {
  if (s.origin == Source::Origin::File) return starsim::calibrate::load_calibration(s.path, s.overrides);
  return starsim::calibrate::parse_calibration(s.text, s.name, s.base_dir, s.overrides);
}
starsim::study::SweepSpec load_sweep(const Source& s) {
  if (s.origin == Source::Origin::File) return starsim::study::load_sweep(s.path, s.overrides);
  return starsim::study::parse_sweep(s.text, s.name, s.base_dir, s.overrides);
}

void bind_scenario(py::module_& m) {
  m.def(
      "sensors",
      [] {
        py::list l;
        for (const auto& b : starsim::scene::builtin_sensors()) {
          py::dict d;
          d["name"] = "builtin:" + b.name;
          d["description"] = b.description;
          d["toml"] = b.text;
          l.append(d);
        }
        return l;
      },
      "The built-in sensors a scenario can name with `sensor = \"builtin:NAME\"`: name, description and the "
      "sensor file's TOML text.");
  py::class_<Source>(m, "Scenario", R"doc(
A scenario: the TOML text of a starsim run, and overrides of its keys.

Build one with Scenario.from_toml(text), Scenario.from_file(path),
Scenario.from_dict(d) or Scenario.default(command). Nothing is validated
until a command uses it (Scene(...), run(...)): then it is parsed by that
command's loader, exactly as `starsim COMMAND` parses it, and bad input raises
pystarsim.InputError with the command line's one-line message naming the file
(the path, <string> or <dict>), the line and the key.
Scenarios are immutable; with_set() returns a new one.)doc")
      .def_static(
          "from_toml",
          [](const std::string& text, const std::string& name, const std::string& base_dir) {
            Source s;
            s.origin = Source::Origin::Text;
            s.text = text;
            s.name = name;
            s.base_dir = base_dir;
            return s;
          },
          py::arg("text"), py::arg("name") = "<string>", py::arg("base_dir") = ".",
          "A scenario from TOML text; `name` stands for the file in messages, relative paths resolve against "
          "`base_dir`.")
      .def_static(
          "from_file",
          [](const std::string& path) {
            Source s;
            s.origin = Source::Origin::File;
            s.text = starsim::scene::read_scenario_text(path);  // InputError naming the file
            s.name = path;
            s.path = path;
            const auto parent = std::filesystem::path(path).parent_path();
            s.base_dir = parent.empty() ? "." : parent.string();
            return s;
          },
          py::arg("path"), "A scenario file (read now; parsed when used, as `starsim COMMAND FILE` parses it).")
      .def_static(
          "from_dict",
          [](const py::dict& d, const std::string& name, const std::string& base_dir) {
            Source s;
            s.origin = Source::Origin::Text;
            s.text = starsim::scene::to_toml_text(to_toml_table(d, name));
            // to_toml_text's first line speaks of --set overrides: say where this text came from.
            if (s.text.rfind("#", 0) == 0) s.text.erase(0, s.text.find('\n') + 1);
            s.text = "# a scenario from a Python dict (pystarsim.Scenario.from_dict)\n" + s.text;
            s.name = name;
            s.base_dir = base_dir;
            return s;
          },
          py::arg("d"), py::arg("name") = "<dict>", py::arg("base_dir") = ".",
          "A scenario from nested dicts (tables), lists of dicts (arrays of tables [[star]]) and values; a value "
          "None leaves its key at the default. The same keys and checks as the TOML file.")
      .def_static(
          "default",
          &scenario_default,
          py::arg("command") = "render",
          "The embedded scenario of `starsim COMMAND` without a file (render, microstep, fieldgrid, starmap, "
          "attitude).")
      .def("with_set", &with_overrides, py::arg("set") = py::none(), py::arg("unset") = py::none(),
           "A copy with more overrides: set={'psf.sigma_px': 0.5, 'microstep.run[name=edge_x].tilt_deg': 7} as "
           "--set KEY=VALUE, unset=['microstep.electrons'] as --unset KEY (unsets apply first).")
      .def_property_readonly("text", [](const Source& s) { return s.text; }, "The TOML text (before overrides).")
      .def_property_readonly("name", [](const Source& s) { return s.name; }, "The file name used in messages.")
      .def_property_readonly("base_dir", [](const Source& s) { return s.base_dir; }, "Where relative paths in the scenario resolve.")
      .def_property_readonly("overrides", [](const Source& s) {
            py::list l;
            for (const auto& o : s.overrides) l.append(o.origin());
            return l;
          }, "The overrides, as the command line would spell them ('--set k=v', '--unset k').")
      .def("to_dict", [](const Source& s) {
            // The effective document (sensor merged, overrides applied), as nested dicts.
            auto doc = starsim::scene::make_document(s.text, s.name, s.overrides, s.base_dir);
            return from_toml(doc.root);
          }, "The effective document (its sensor merged in, overrides applied) as nested dicts: edit it and use "
             "Scenario.from_dict.")
      .def("to_toml", [](const Source& s) {
            return starsim::scene::make_document(s.text, s.name, s.overrides, s.base_dir).text;
          }, "The effective document as TOML text (the text itself when it names no sensor and has no overrides).")
      .def_property_readonly("sensor", [](const Source& s) {
            // The sensor the effective document names, and the keys it changes (scene/sensor.h).
            const auto doc = starsim::scene::make_document(s.text, s.name, s.overrides, s.base_dir);
            const auto info = starsim::scene::describe_sensor(doc.root, s.name, s.base_dir);
            py::dict d;
            d["name"] = info.name;
            d["description"] = info.description;
            py::list changes;
            for (const auto& c : info.changes) changes.append(c);
            d["changes"] = changes;
            d["summary"] = info.summary();
            return d;
          }, "The sensor the scenario names (`sensor = \"builtin:hu2017\"` or a path; name '' when it describes "
             "its own): name, description, changes (the keys it sets to other values, as the reports list them) "
             "and the reports' one-line summary.")
      .def("__repr__", [](const Source& s) {
        std::string r = "Scenario(" + s.name;
        if (!s.command.empty()) r += ", command=" + s.command;
        if (!s.overrides.empty()) r += ", " + std::to_string(s.overrides.size()) + " overrides";
        return r + ")";
      });
}

}  // namespace pystarsim
