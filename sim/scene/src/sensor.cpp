#include "starsim/scene/sensor.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "starsim/core/error.h"
#include "starsim/core/run_inputs.h"
#include "starsim/scene/param_table.h"
#include "starsim/scene/scenario.h"

namespace starsim::scene {

const std::string& builtin_hu2017_sensor_text();  // builtin_sensors.cpp (generated)

namespace {

constexpr const char* kBuiltin = "builtin:";
// Keys of sensor sections that belong to a study (they name its runs or
// choose what it evaluates): never a change of the sensor.
const std::set<std::string> kStudyKeys{"compensation.reference_x", "compensation.reference_y",
                                       "compensation.methods"};

std::string line_of(const std::string& file, const toml::node& n) {
  const auto l = n.source().begin.line;
  return l > 0 ? file + ":" + std::to_string(l) : file;
}

std::string text_of(const toml::node& n) {
  if (const auto d = n.as_floating_point()) {  // shortest round trip: 132.6, not 132.59999999999999
    char b[32];
    const auto r = std::to_chars(b, b + sizeof b, d->get());
    std::string t(b, r.ptr);
    if (t.find_first_of(".en") == std::string::npos) t += ".0";
    return t;
  }
  std::ostringstream os;
  n.visit([&](const auto& v) { os << v; });
  return os.str();
}

bool same_value(const toml::node& a, const toml::node& b) {
  if (a.is_number() && b.is_number()) return a.value<double>() == b.value<double>();
  if (a.is_table() != b.is_table()) return false;
  return a.type() == b.type() && text_of(a) == text_of(b);
}

// Equal documents: the same keys with the same values (numbers by value).
bool same_tree(const toml::node& a, const toml::node& b) {
  if (const toml::table* ta = a.as_table()) {
    const toml::table* tb = b.as_table();
    if (!tb || ta->size() != tb->size()) return false;
    for (auto&& [k, v] : *ta) {
      const toml::node* w = tb->get(k.str());
      if (!w || !same_tree(v, *w)) return false;
    }
    return true;
  }
  if (const toml::array* aa = a.as_array()) {
    const toml::array* ab = b.as_array();
    if (!ab || aa->size() != ab->size()) return false;
    for (std::size_t i = 0; i < aa->size(); ++i)
      if (!same_tree(*aa->get(i), *ab->get(i))) return false;
    return true;
  }
  return same_value(a, b);
}

// Records where each node of the copy `dst` came from (its twin in `src`).
void note_origins(const toml::node& src, const toml::node& dst, const std::string& file, Origins& origins) {
  origins[&dst] = line_of(file, src);
  if (const toml::table* st = src.as_table()) {
    const toml::table& dt = *dst.as_table();
    for (auto&& [k, v] : *st) note_origins(v, *dt.get(k.str()), file, origins);
  } else if (const toml::array* sa = src.as_array()) {
    const toml::array& da = *dst.as_array();
    for (std::size_t i = 0; i < sa->size(); ++i) note_origins(*sa->get(i), *da.get(i), file, origins);
  }
}

// Adds to `dst` every key of `src` it lacks, recursing into tables both have.
void merge_under(toml::table& dst, const toml::table& src, const std::string& file, Origins& origins) {
  for (auto&& [k, v] : src) {
    toml::node* d = dst.get(k.str());
    if (!d) {
      dst.insert(k, v);
      note_origins(v, *dst.get(k.str()), file, origins);
    } else if (d->is_table() && v.is_table()) {
      merge_under(*d->as_table(), *v.as_table(), file, origins);
    }
  }
}

// The `sensor` value after the overrides, and where it was given; empty
// when there is none.
std::string sensor_name(const toml::table& doc, const std::string& file_name, const std::vector<Override>& overrides,
                        std::string& where) {
  toml::table probe;
  if (const toml::node* n = doc.get("sensor")) probe.insert("sensor", *n);
  Origins origins;
  std::vector<Override> mine;
  for (const Override& o : overrides)
    if (o.key == "sensor") mine.push_back(o);
  apply_overrides(probe, mine, origins);
  const toml::node* n = probe.get("sensor");
  if (!n) return "";
  const auto it = origins.find(n);
  where = it != origins.end() ? it->second : line_of(file_name, *doc.get("sensor"));
  if (!n->is_string() || n->value<std::string>()->empty())
    throw InputError(where + ": key 'sensor': must name a sensor: " + builtin_sensor_names() +
                     " or a sensor file's path");
  return *n->value<std::string>();
}

void check_sensor_document(const toml::table& s, const std::string& file) {
  const auto& sections = sensor_sections();
  for (auto&& [k, v] : s) {
    const std::string key(k.str());
    const std::string at = line_of(file, v);
    if (key == "description") {
      if (!v.is_string()) throw InputError(at + ": key 'description': must be a string");
    } else if (key == "sensor") {
      throw InputError(at + ": key 'sensor': a sensor file cannot name another sensor");
    } else if (std::find(sections.begin(), sections.end(), key) == sections.end()) {
      std::string list;
      for (const auto& x : sections) list += (list.empty() ? "[" : ", [") + x + "]";
      throw InputError(at + ": " + (v.is_table() ? "section [" + key + "]" : "key '" + key + "'") +
                       ": not part of a sensor (a sensor file holds " + list +
                       " and a description; the study's sections go in the scenario)");
    } else if (!v.is_table()) {
      throw InputError(at + ": key '" + key + "': must be a table ([" + key + "])");
    }
  }
}

void collect_changes(const toml::table& sensor, const toml::table& doc, const std::string& path,
                     std::vector<std::string>& out) {
  for (auto&& [k, v] : doc) {  // keys the scenario sets that the sensor does not
    const std::string q = path + "." + std::string(k.str());
    if (!sensor.get(k.str()) && !kStudyKeys.count(q))
      out.push_back(q + (v.is_table() ? " (a table the sensor does not set)" : " = " + text_of(v) +
                                                                                   " (not set by the sensor)"));
  }
  for (auto&& [k, v] : sensor) {
    const std::string q = path + "." + std::string(k.str());
    const toml::node* d = doc.get(k.str());
    if (!d) {
      out.push_back(q + " removed (sensor: " + text_of(v) + ")");
    } else if (v.is_table() && d->is_table()) {
      collect_changes(*v.as_table(), *d->as_table(), q, out);
    } else if (!same_value(v, *d) && !kStudyKeys.count(q)) {
      out.push_back(q + " = " + text_of(*d) + " (sensor: " + text_of(v) + ")");
    }
  }
}

}  // namespace

const std::vector<std::string>& sensor_sections() {
  static const std::vector<std::string> s{"camera", "photometry", "psf", "detector", "centroid", "compensation"};
  return s;
}

const std::vector<BuiltinSensor>& builtin_sensors() {
  static const std::vector<BuiltinSensor> s = [] {
    std::vector<BuiltinSensor> v{{"hu2017", "<builtin:hu2017>", builtin_hu2017_sensor_text(), ""}};
    for (auto& b : v) b.description = parse_toml(b.text, b.file)["description"].value_or(std::string());
    return v;
  }();
  return s;
}

const BuiltinSensor* find_builtin_sensor(const std::string& name) {
  const std::string short_name = name.rfind(kBuiltin, 0) == 0 ? name.substr(std::strlen(kBuiltin)) : name;
  for (const auto& b : builtin_sensors())
    if (b.name == short_name) return &b;
  return nullptr;
}

std::string sensor_named_by(const std::string& value, const std::string& where) {
  Override o{"sensor", value};
  o.label = where;
  std::string at;
  return sensor_name(toml::table{}, where, {o}, at);
}

std::string builtin_sensor_names() {
  std::string s;
  for (const auto& b : builtin_sensors()) s += (s.empty() ? "\"" : ", \"") + std::string(kBuiltin) + b.name + "\"";
  return s;
}

std::string SensorInfo::summary() const {
  std::string s = name.empty() ? "described in the scenario itself (no `sensor` key)" : name;
  if (!description.empty()) s += ", " + description;
  if (!name.empty()) {
    if (changes.empty()) {
      s += "; unchanged";
    } else {
      s += "; changed here: ";
      for (std::size_t i = 0; i < changes.size(); ++i) s += (i ? "; " : "") + changes[i];
    }
  }
  return s;
}

std::string read_sensor_text(const std::string& name, const std::string& where, const std::string& base_dir,
                             std::string& file) {
  std::string text;
  if (name.rfind(kBuiltin, 0) == 0) {
    const BuiltinSensor* b = find_builtin_sensor(name);
    if (!b)
      throw InputError(where + ": key 'sensor': '" + name + "' is not a built-in sensor (there is " +
                       builtin_sensor_names() + ")");
    file = "<" + name + ">";
    text = b->text;
  } else {
    std::filesystem::path p(name);
    if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
    file = p.string();
    try {
      text = read_scenario_text(file);
    } catch (const InputError& e) {
      throw InputError(where + ": key 'sensor': " + e.what());
    }
  }
  return text;
}

std::string named_sensor_text(const std::string& scenario_text, const std::string& file_name,
                              const std::string& base_dir) {
  const toml::table doc = parse_toml(scenario_text, file_name);
  const toml::node* n = doc.get("sensor");
  if (!n || !n->is_string()) return "";
  std::string file;
  return read_sensor_text(*n->value<std::string>(), line_of(file_name, *n), base_dir, file);
}

toml::table load_sensor_document(const std::string& name, const std::string& where, const std::string& base_dir,
                                 std::string& file) {
  const std::string text = read_sensor_text(name, where, base_dir, file);
  toml::table doc = parse_toml(text, file);
  check_sensor_document(doc, file);
  return doc;
}

std::set<const toml::node*> merge_sensor(toml::table& doc, Origins& origins, const std::string& file_name,
                                         const std::string& base_dir, const std::vector<Override>& overrides) {
  std::string where;
  const std::string name = sensor_name(doc, file_name, overrides, where);
  std::set<const toml::node*> whole;
  if (name.empty()) return whole;
  std::string file;
  const toml::table sensor = load_sensor_document(name, where, base_dir, file);
  for (auto&& [k, v] : sensor) {
    if (k.str() == "description") continue;
    toml::node* d = doc.get(k.str());
    if (!d) {
      doc.insert(k, v);
      const toml::node* added = doc.get(k.str());
      note_origins(v, *added, file, origins);
      whole.insert(added);
    } else if (d->is_table()) {
      // A section equal to the sensor's (a run folder's merged scenario.toml,
      // rerun) is the sensor's too: a command may leave it unread.
      if (same_tree(*d, v)) whole.insert(d);
      merge_under(*d->as_table(), *v.as_table(), file, origins);
    }  // else the scenario's non-table value wins, and its loader says what is wrong with it
  }
  // sensor_unset: keys of the sensor this scenario removes (a k-sigma
  // threshold rule has no use for the sensor's fixed threshold_dn).
  if (const toml::node* u = doc.get("sensor_unset")) {
    const std::string at = line_of(file_name, *u);
    const toml::array* a = u->as_array();
    if (!a) throw InputError(at + ": key 'sensor_unset': must be a list of keys, e.g. [\"centroid.threshold_dn\"]");
    std::vector<Override> unsets;
    for (const toml::node& e : *a) {
      if (!e.is_string()) throw InputError(at + ": key 'sensor_unset': must be a list of keys (strings)");
      Override o = parse_unset(*e.value<std::string>());
      o.label = at + ": sensor_unset '" + o.key + "'";
      const std::string section = o.key.substr(0, o.key.find_first_of(".["));
      if (std::find(sensor_sections().begin(), sensor_sections().end(), section) == sensor_sections().end() ||
          o.key.find('.') == std::string::npos)
        throw InputError(o.label + ": not a key of a sensor section");
      unsets.push_back(o);
    }
    apply_overrides(doc, unsets, origins);
  }
  return whole;
}

SensorInfo describe_sensor(const toml::table& doc, const std::string& where, const std::string& base_dir) {
  SensorInfo info;
  const toml::node* n = doc.get("sensor");
  if (!n || !n->is_string()) return info;
  info.name = *n->value<std::string>();
  std::string file;
  const toml::table sensor = load_sensor_document(info.name, where, base_dir, file);
  if (const auto d = sensor["description"].value<std::string>()) info.description = *d;
  for (const auto& section : sensor_sections()) {
    const toml::table* s = sensor.get_as<toml::table>(section);
    const toml::table* d = doc.get_as<toml::table>(section);
    if (s && d) {
      collect_changes(*s, *d, section, info.changes);
    } else if (s) {
      info.changes.push_back(section + " removed");
    } else if (d) {
      collect_changes(toml::table{}, *d, section, info.changes);
    }
  }
  return info;
}

}  // namespace starsim::scene
