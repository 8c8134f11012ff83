// JSON save/load of compensation models (compensation_json.h).
#include "starsim/analysis/compensation_json.h"

#include "compensation_detail.h"
#include "starsim/analysis/compensation_fourier2d.h"
#include "starsim/analysis/compensation_integrated.h"
#include "starsim/analysis/compensation_series.h"
#include "starsim/core/error.h"
#include "starsim/core/limits.h"
#include "starsim/core/run_inputs.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace starsim::analysis {

namespace {

constexpr const char* kModelFormat = "starsim.compensation_model";
constexpr const char* kSetFormat = "starsim.compensation_set";
constexpr int kVersion = 1;
using json = nlohmann::json;

json num_or_null(double v) { return std::isfinite(v) ? json(v) : json(); }

json stats_json(const FitStats& s) {
  return {{"points", s.points},           {"coefficients", s.coefficients},
          {"runs", s.runs},               {"rank", s.rank},
          {"rms_residual_px", num_or_null(s.rms_residual)},
          {"condition", num_or_null(s.condition)},
          {"u_min", num_or_null(s.u_min)}, {"u_max", num_or_null(s.u_max)},
          {"step_px", num_or_null(s.step_px)}};
}

// Field access with one-line ParamErrors naming the key.
const json& field(const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end()) throw ParamError(key, "missing field");
  return *it;
}
std::string get_string(const json& j, const char* key) {
  const json& v = field(j, key);
  if (!v.is_string()) throw ParamError(key, "must be a string");
  return v.get<std::string>();
}
double get_number(const json& j, const char* key) {
  const json& v = field(j, key);
  if (!v.is_number()) throw ParamError(key, "must be a number");
  return v.get<double>();
}
double get_number_or_nan(const json& j, const char* key) {  // stats: null = NaN
  const json& v = field(j, key);
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!v.is_number()) throw ParamError(key, "must be a number or null");
  return v.get<double>();
}
long long get_int(const json& j, const char* key) {
  const json& v = field(j, key);
  if (!v.is_number_integer()) throw ParamError(key, "must be an integer");
  return v.get<long long>();
}
std::vector<double> get_numbers(const json& j, const char* key) {
  const json& v = field(j, key);
  if (!v.is_array()) throw ParamError(key, "must be an array of numbers");
  std::vector<double> out;
  for (const json& e : v) {
    if (!e.is_number()) throw ParamError(key, "must be an array of numbers");
    out.push_back(e.get<double>());
  }
  return out;
}

FitStats parse_stats(const json& j) {
  const json& s = field(j, "stats");
  if (!s.is_object()) throw ParamError("stats", "must be an object");
  FitStats st;
  auto count = [&](const char* key) {
    const long long v = get_int(s, key);
    if (v < 0) throw ParamError(key, "must not be negative");
    return v;
  };
  st.points = std::size_t(count("points"));
  st.coefficients = std::size_t(count("coefficients"));
  st.runs = std::size_t(count("runs"));
  st.rank = int(count("rank"));
  st.rms_residual = get_number_or_nan(s, "rms_residual_px");
  st.condition = get_number_or_nan(s, "condition");
  st.u_min = get_number_or_nan(s, "u_min");
  st.u_max = get_number_or_nan(s, "u_max");
  st.step_px = get_number_or_nan(s, "step_px");
  return st;
}

void check_header(const json& j, const char* format) {
  if (!j.is_object()) throw ParamError("model", "a compensation file must be a JSON object");
  const std::string f = get_string(j, "format");
  if (f != format)
    throw ParamError("format", "expected \"" + std::string(format) + "\", got \"" + f + "\"");
  const long long v = get_int(j, "version");
  if (v != kVersion)
    throw ParamError("version", "unsupported version " + std::to_string(v) + " (this build reads " +
                                    std::to_string(kVersion) + ")");
  const std::string c = get_string(j, "convention");
  if (c != kSubpixelConvention)
    throw ParamError("convention", "file uses \"" + c + "\", this build uses \"" +
                                       kSubpixelConvention + "\"");
}

Domain parse_domain(const json& j) {
  const std::string d = get_string(j, "domain");
  if (d == "step") return Domain::Step;
  if (d == "position") return Domain::Position;
  throw ParamError("domain", "must be \"step\" or \"position\", got \"" + d + "\"");
}

void require_domain(Domain got, Domain want, const std::string& method) {
  if (got != want)
    throw ParamError("domain", "method '" + method + "' must have domain \"" +
                                   domain_name(want) + "\"");
}

int checked_int(long long v, const char* key) {
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    throw ParamError(key, "out of range");
  return int(v);
}

ModelPtr parse_model(const json& j) {
  check_header(j, kModelFormat);
  const std::string method = get_string(j, "method");
  const Axis axis = axis_from_name(get_string(j, "axis").c_str());
  const Domain domain = parse_domain(j);
  const FitStats stats = parse_stats(j);
  if (method == "polynomial" || method == "sine" || method == "fourier") {
    const std::string basis = get_string(j, "basis");
    Basis1D b;
    if (method == "polynomial") {
      if (basis != "polynomial") throw ParamError("basis", "must be \"polynomial\" for method polynomial");
      const std::vector<double> range = get_numbers(j, "u_range");
      if (range.size() != 2) throw ParamError("u_range", "must be [u_lo, u_hi]");
      b = Basis1D{BasisKind::Polynomial, checked_int(get_int(j, "order"), "order"), range[0],
                  range[1]};
    } else {
      if (basis != "fourier") throw ParamError("basis", "must be \"fourier\" for method " + method);
      const int k = checked_int(get_int(j, "harmonics"), "harmonics");
      if (method == "sine" && k != 1) throw ParamError("harmonics", "method sine has 1 harmonic");
      if (method == "fourier" && k == 1)
        throw ParamError("harmonics", "a 1-harmonic Fourier series is written as method sine");
      b = Basis1D{BasisKind::Fourier, k, 0.0, 1.0};
    }
    return std::make_shared<const SeriesModel>(axis, domain, b, get_numbers(j, "coefficients"),
                                               stats);
  }
  if (method == "fourier2d") {
    require_domain(domain, Domain::Position, method);
    return std::make_shared<const Fourier2dModel>(
        axis, checked_int(get_int(j, "harmonics_u"), "harmonics_u"),
        checked_int(get_int(j, "harmonics_v"), "harmonics_v"), get_numbers(j, "coefficients"),
        stats);
  }
  if (method == "integrated") {
    require_domain(domain, Domain::Position, method);
    const ModelPtr inner = parse_model(field(j, "step_model"));
    auto step = std::dynamic_pointer_cast<const SeriesModel>(inner);
    if (!step || step->domain() != Domain::Step)
      throw ParamError("step_model", "must be a step-domain polynomial, sine or fourier model");
    if (step->axis() != axis) throw ParamError("step_model", "is for the other axis");
    auto m = std::make_shared<const IntegratedModel>(
        step, get_number(j, "step_px"), get_string(j, "form"),
        checked_int(get_int(j, "table_size"), "table_size"), get_number(j, "offset_px"),
        get_string(j, "constant"));
    return m;
  }
  throw ParamError("method", "unknown compensation method '" + method +
                                 "' (known: polynomial, sine, fourier, fourier2d, integrated)");
}

Provenance parse_provenance(const json& j) {
  Provenance p;
  if (auto it = j.find("centroider"); it != j.end()) p.centroider = *it;
  if (auto it = j.find("scenario"); it != j.end()) p.scenario = *it;
  return p;
}

}  // namespace

json to_json(const CompensationModel& m, const Provenance& prov) {
  json j;
  j["format"] = kModelFormat;
  j["version"] = kVersion;
  j["method"] = m.method();
  j["axis"] = axis_name(m.axis());
  j["domain"] = domain_name(m.domain());
  j["convention"] = kSubpixelConvention;
  const json params = m.parameters_json();
  for (auto it = params.begin(); it != params.end(); ++it) j[it.key()] = it.value();
  j["stats"] = stats_json(m.stats());
  j["centroider"] = prov.centroider;
  j["scenario"] = prov.scenario;
  return j;
}

json to_json(const CorrectionSet& set, const Provenance& prov) {
  set.validate();
  json j;
  j["format"] = kSetFormat;
  j["version"] = kVersion;
  j["convention"] = kSubpixelConvention;
  j["x"] = set.x ? to_json(*set.x) : json();
  j["y"] = set.y ? to_json(*set.y) : json();
  j["centroider"] = prov.centroider;
  j["scenario"] = prov.scenario;
  return j;
}

LoadedModel model_from_json(const json& j) {
  LoadedModel out;
  out.model = parse_model(j);
  out.provenance = parse_provenance(j);
  return out;
}

LoadedSet correction_set_from_json(const json& j) {
  if (!j.is_object()) throw ParamError("model", "a compensation file must be a JSON object");
  LoadedSet out;
  const std::string f = get_string(j, "format");
  if (f == kModelFormat) {
    LoadedModel m = model_from_json(j);
    (m.model->axis() == Axis::X ? out.set.x : out.set.y) = m.model;
    out.provenance = m.provenance;
  } else {
    if (f != kSetFormat)
      throw ParamError("format", "expected \"" + std::string(kModelFormat) + "\" or \"" +
                                     kSetFormat + "\", got \"" + f + "\"");
    check_header(j, kSetFormat);
    for (const char* key : {"x", "y"}) {
      const json& v = field(j, key);
      if (v.is_null()) continue;
      ModelPtr m;
      try {
        m = parse_model(v);
      } catch (const ParamError& e) {
        throw ParamError(std::string(key) + "." + e.key(), e.reason());
      }
      (key[0] == 'x' ? out.set.x : out.set.y) = m;
    }
    out.provenance = parse_provenance(j);
  }
  out.set.validate();
  return out;
}

void save_json_file(const std::string& path, const json& j) {
  std::ofstream f(path);
  if (!f) throw InputError(path + ": cannot open for writing");
  f << j.dump(2) << '\n';
  if (!f) throw InputError(path + ": write failed");
}

json load_json_file(const std::string& path) {
  std::string text = read_text_file(path, kMaxJsonBytes, "model JSON");
  note_input(path);
  return parse_json_text(text, path);
}

json parse_json_text(std::string_view text, const std::string& path) {
  check_json_nesting(text, path);
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e400
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

}  // namespace starsim::analysis
