// pystarsim.run(command, scenario): any experiment of the command line, in
// process, by the same driver (so its folder is byte-identical to
// `starsim COMMAND`'s), with its result tables read back as numpy arrays.
#include <pybind11/stl.h>

#include <stdlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "convert.h"
#include "scenario_source.h"
#include "starsim/analysis/compensation_json.h"
#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"
#include "starsim/experiments/microstep_report.h"
#include "starsim/io/csv.h"
#include "starsim/io/frames.h"
#include "starsim/io/output_dir.h"
#include "starsim/render/render_job.h"
#include "starsim/study/sweep_run.h"

namespace pystarsim {

namespace fs = std::filesystem;
namespace an = starsim::analysis;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}

// A cell as a number: the whole text parses (nan, inf accepted).
bool parse_number(const std::string& t, double& v) {
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  v = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}
bool integer_literal(const std::string& t) {
  if (t.empty() || t.size() > 18) return false;
  std::size_t i = (t[0] == '-' || t[0] == '+') ? 1 : 0;
  if (i == t.size()) return false;
  for (; i < t.size(); ++i)
    if (t[i] < '0' || t[i] > '9') return false;
  return true;
}

// One CSV table as {column: array}: int64 when every cell is an integer,
// float64 when every cell is a number or empty (NaN), else an array of str.
py::dict table_arrays(const starsim::io::CsvTable& t) {
  py::module_ np = py::module_::import("numpy");
  py::dict d;
  const std::size_t n = t.rows();
  for (std::size_t c = 0; c < t.columns().size(); ++c) {
    bool numeric = true, integer = true, any = false;
    std::vector<double> v(n);
    for (std::size_t r = 0; r < n; ++r) {
      const std::string& s = t.text(r, c);
      if (s.empty()) {
        v[r] = std::nan("");
        integer = false;
        continue;
      }
      any = true;
      if (!parse_number(s, v[r])) {
        numeric = false;
        break;
      }
      if (integer && !integer_literal(s)) integer = false;
    }
    if (!any && n > 0) numeric = false;  // an all-empty column stays text
    py::object col;
    if (numeric && integer && n > 0) {
      py::array_t<std::int64_t> a{py::ssize_t(n)};
      for (std::size_t r = 0; r < n; ++r) a.mutable_at(py::ssize_t(r)) = std::stoll(t.text(r, c));
      col = a;
    } else if (numeric) {
      col = to_array(std::move(v));
    } else {
      py::list l;
      for (std::size_t r = 0; r < n; ++r) l.append(py::str(t.text(r, c)));
      col = np.attr("array")(l, py::arg("dtype") = "str");
    }
    d[py::str(t.columns()[c])] = col;
  }
  return d;
}

std::string key_of(const fs::path& rel) {
  fs::path k = rel;
  k.replace_extension();
  return k.generic_string();
}

// A run's table from memory (io::TableCapture): numpy arrays of the
// column's own type (int64, float64, str), no guessing from text.
py::dict captured_arrays(const starsim::io::Table& t) {
  py::module_ np = py::module_::import("numpy");
  py::dict d = table_columns(t);
  for (const auto& c : t.columns())
    if (c.type == starsim::io::ColumnType::Text)
      d[c.name.c_str()] = np.attr("array")(d[c.name.c_str()], py::arg("dtype") = "str");
  return d;
}

// Everything of a result folder a notebook wants: tables (those the run
// wrote from memory as they were, with units; any other CSV parsed), texts,
// models, frames.
py::dict read_folder(const fs::path& dir, bool images, const std::map<std::string, starsim::io::Table>& captured) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), dir));
  std::sort(files.begin(), files.end());
  py::dict tables, texts, models, frames, units;
  for (const auto& rel : files) {
    const std::string ext = rel.extension().string();
    const fs::path full = dir / rel;
    if (ext == ".csv") {
      if (const auto it = captured.find(rel.generic_string()); it != captured.end()) {
        tables[py::str(key_of(rel))] = captured_arrays(it->second);
        py::dict u;
        for (const auto& c : it->second.columns()) u[c.name.c_str()] = c.unit;
        units[py::str(key_of(rel))] = u;
        continue;
      }
      tables[py::str(key_of(rel))] = table_arrays(starsim::io::CsvTable::parse(read_text(full), rel.generic_string()));
    } else if (ext == ".json") {
      const std::string text = read_text(full);
      const nlohmann::json j = an::parse_json_text(text, rel.generic_string());
      const std::string format = j.is_object() && j.contains("format") && j["format"].is_string() ? j["format"].get<std::string>() : "";
      if (format == "starsim.compensation_model")
        models[py::str(key_of(rel))] = py::cast(std::const_pointer_cast<an::CompensationModel>(an::model_from_json(j).model));
      else if (format == "starsim.compensation_set")
        models[py::str(key_of(rel))] = py::cast(an::correction_set_from_json(j).set);
      texts[py::str(rel.generic_string())] = text;
    } else if (ext == ".md" || ext == ".toml" || ext == ".txt" || ext == ".reg" || ext == ".sbatch" || ext == ".sh") {
      texts[py::str(rel.generic_string())] = read_text(full);
    } else if (images && (ext == ".fits" || ext == ".fit" || ext == ".fts")) {
      starsim::ImageF img;
      try {
        py::gil_scoped_release nogil;
        img = starsim::io::read_frame(full);
      } catch (const starsim::InputError&) {
        continue;  // not a 2-D frame (fieldgrid's map cubes): the tables hold its numbers
      }
      frames[py::str(key_of(rel))] = to_array(std::move(img));
    }
  }
  py::dict out;
  out["tables"] = tables;
  out["units"] = units;
  out["texts"] = texts;
  out["models"] = models;
  out["images"] = frames;
  return out;
}

// A private folder for a run whose results are only wanted in memory.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string templ = (fs::temp_directory_path() / "pystarsim-XXXXXX").string();
    if (!::mkdtemp(templ.data())) throw starsim::OutputError(templ + ": cannot create a temporary folder: " + std::strerror(errno));
    path = templ;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// A keyword's value as the command line's text for it: ints as decimals
// (any size: the loader refuses what is out of range, as for --seed), strings
// as given, a list or tuple of strings comma-joined (--format a,b).
std::string option_text(const std::string& name, const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v)) return py::str(py::repr(v)).cast<std::string>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out;
    for (const py::handle& e : v) {
      if (!py::isinstance<py::str>(e)) throw py::type_error(name + ": a list of strings is expected");
      out += (out.empty() ? "" : ",") + e.cast<std::string>();
    }
    return out;
  }
  throw py::type_error(name + ": expected an int, a str or a list of str, not " +
                       py::str(py::type::of(v).attr("__name__")).cast<std::string>());
}

// The command's key options (scene::key_options(): frames, seed, formats,
// attitudes) given as keywords -> overrides of their keys, as the command
// line makes them, appended to the source; their command-line form is added
// to `line` (the recorded command line).
void add_key_options(const std::string& command, Source& src, const py::dict& opts, std::vector<std::string>& line) {
  for (const auto& o : starsim::scene::key_options()) {
    if (command != o.command) continue;
    const std::string kw = std::string(o.name) == "format" ? "formats" : o.name;  // Python's plural
    if (!opts.contains(kw.c_str()) || opts[kw.c_str()].is_none()) continue;
    const std::string text = option_text(kw, opts[kw.c_str()]);
    src.overrides.push_back(starsim::scene::key_option_override(o, text, kw + "=" + text));
    line.insert(line.end(), {std::string("--") + o.name, text});
  }
}

// The command line equivalent to this call (io::set_recorded_command_line):
// what `starsim COMMAND ...` records, so both folders are byte-identical.
std::vector<std::string> equivalent_command_line(const std::string& command, const Source& src) {
  std::vector<std::string> line{"starsim", command};
  if (src.origin == Source::Origin::File) line.push_back(src.path);
  else if (src.origin == Source::Origin::Text) line.push_back(src.name);
  for (const auto& o : src.overrides) {
    if (!o.label.empty()) continue;  // key options: added by add_key_options
    line.push_back(o.unset ? "--unset" : "--set");
    line.push_back(o.unset ? o.key : o.key + "=" + o.value);
  }
  return line;
}

// Runs `command` into `out_dir` (GIL released); returns the driver's summary.
std::string run_into(const std::string& command, Source src, const std::string& out_dir, bool force,
                     const starsim::Monitor& monitor, const py::dict& opts) {
  auto opt = [&](const char* k) -> py::object { return opts.contains(k) ? py::object(opts[k]) : py::none(); };
  auto check_only = [&](std::initializer_list<const char*> allowed) {
    for (const auto& [k, v] : opts) {
      const std::string key = py::str(k);
      if (v.is_none()) continue;
      if (std::find_if(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; }) == allowed.end())
        throw py::type_error("run('" + command + "'): unexpected option '" + key + "'");
    }
  };
  std::vector<std::string> line = equivalent_command_line(command, src);
  add_key_options(command, src, opts, line);
  if (command == "microstep" && !opt("frames_format").is_none())
    line.insert(line.end(), {"--frames", option_text("frames_format", opt("frames_format"))});
  starsim::io::set_recorded_command_line(line);
  const starsim::InputScope inputs;  // this run's inputs: no output may replace one
  if (command == "render") {
    check_only({"frames", "seed", "formats"});
    starsim::render::RenderOptions o;
    o.out_dir = out_dir;
    o.force = force;
    o.monitor = monitor;
    const auto s = load_render(src);
    py::gil_scoped_release nogil;
    return starsim::render::run_render(s, o);
  }
  if (command == "microstep") {
    check_only({"frames_format"});
    starsim::experiments::MicrostepOptions o;
    o.force = force;
    o.monitor = monitor;
    if (!opt("frames_format").is_none()) {
      o.frames_format = option_text("frames_format", opt("frames_format"));
      starsim::experiments::check_frames_format(o.frames_format, "frames_format=" + o.frames_format);
    }
    const auto s = load_microstep(src);
    py::gil_scoped_release nogil;
    return starsim::experiments::run_microstep(s, out_dir, o);
  }
  if (command == "fieldgrid") {
    check_only({});
    starsim::study::FieldGridOptions o;
    o.force = force;
    o.monitor = monitor;
    const auto s = load_fieldgrid(src);
    py::gil_scoped_release nogil;
    return starsim::study::run_fieldgrid(s, out_dir, o);
  }
  if (command == "starmap") {
    check_only({"frames", "seed", "formats"});
    starsim::starmap::StarmapOptions o;
    o.out_dir = out_dir;
    o.force = force;
    o.monitor = monitor;
    const auto s = load_starmap(src);
    py::gil_scoped_release nogil;
    return starsim::starmap::run_starmap(s, o);
  }
  if (command == "attitude") {
    check_only({"attitudes", "seed"});
    starsim::attitude::AttitudeMcOptions o;
    o.out_dir = out_dir;
    o.force = force;
    o.monitor = monitor;
    const auto s = load_attitude(src);
    py::gil_scoped_release nogil;
    return starsim::attitude::run_attitude_mc(s, o);
  }
  if (command == "calibrate") {
    check_only({});
    starsim::calibrate::CalibrateOptions o;
    o.force = force;
    o.monitor = monitor;
    const auto s = load_calibrate(src);
    py::gil_scoped_release nogil;
    return starsim::calibrate::run_calibrate(s, out_dir, o);
  }
  if (command == "sweep") {
    check_only({"resume"});
    starsim::study::SweepOptions o;
    o.force = force;
    o.resume = !opt("resume").is_none() && opt("resume").cast<bool>();
    o.monitor = monitor;
    const auto spec = load_sweep(src);
    py::gil_scoped_release nogil;
    const auto plan = starsim::study::plan_sweep(spec);
    return starsim::study::run_sweep(plan, out_dir, o).summary;
  }
  throw py::value_error("run: unknown command '" + command +
                        "' (render, microstep, fieldgrid, starmap, attitude, calibrate, sweep)");
}

}  // namespace

void bind_experiments(py::module_& m) {
  m.def(
      "_key_options",
      [] {
        py::list l;
        for (const auto& o : starsim::scene::key_options())
          l.append(py::make_tuple(o.command, std::string(o.name) == "format" ? "formats" : o.name, o.name, o.key));
        return l;
      },
      "(command, keyword, CLI option without --, scenario key) of every option that sets a scenario key.");
  m.def(
      "_run",
      [](const std::string& command, const py::object& scenario, const py::object& out, bool force,
         const py::object& threads, const py::object& progress, bool images, const py::dict& opts) {
        Source src;
        if (scenario.is_none()) {
          if (command == "calibrate" || command == "sweep")
            throw starsim::InputError(command + ": a scenario is required (a [" + command + "] file: scenarios/" +
                                      (command == "sweep" ? "sweeps" : "calibrate") + "/)");
          if (std::find(commands().begin(), commands().end(), command) == commands().end())
            throw py::value_error("run: unknown command '" + command +
                                  "' (render, microstep, fieldgrid, starmap, attitude, calibrate, sweep)");
          src = scenario_default(command);
        } else {
          src = scenario.cast<Source>();
        }
        std::optional<TempDir> tmp;
        std::string dir;
        if (out.is_none()) {
          tmp.emplace();
          dir = (tmp->path / "run").string();
        } else {
          dir = out.cast<std::string>();  // run() passes os.fspath(out)
        }
        // One run at a time keeps its tables (io::TableCapture); wait for
        // another Python thread's run without holding the GIL.
        static std::mutex one_run;
        std::unique_lock<std::mutex> lock(one_run, std::defer_lock);
        {
          py::gil_scoped_release nogil;
          lock.lock();
        }
        starsim::io::TableCapture capture;
        CallReport report(command, progress);
        std::string summary;
        {
          ThreadLimit limit(threads);
          try {
            summary = run_into(command, src, dir, force, report.monitor(), opts);
          } catch (...) {
            report.finish();
            throw;
          }
        }
        report.finish();
        py::dict result = read_folder(dir, images, capture.take());
        result["command"] = command;
        result["summary"] = summary;
        result["out"] = out.is_none() ? py::object(py::none()) : py::object(py::str(dir));
        return result;
      },
      py::arg("command"), py::arg("scenario"), py::arg("out"), py::arg("force"), py::arg("threads"),
      py::arg("progress"), py::arg("images"), py::arg("options"),
      "The driver behind pystarsim.run (which see).");
}

}  // namespace pystarsim
