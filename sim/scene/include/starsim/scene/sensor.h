#pragma once
// A sensor: the camera, photometry, optics (PSF and field terms), detector,
// centroider and compensation-model form that every study of one star
// sensor shares. A scenario takes a sensor whole with the top-level key
//
//   sensor = "builtin:hu2017"     a built-in sensor (scenarios/sensors/, compiled in)
//   sensor = "sensors/mine.toml"  a sensor file, relative to the scenario's folder
//
// and keeps its study-specific sections ([scene], [microstep], [sky], ...)
// beside it. The sensor's tables are merged under the scenario's, key by key:
// a key the scenario (or a --set override) writes wins, and each such key
// whose value differs from the sensor's is a change the reports list.
// `sensor_unset = ["centroid.threshold_dn"]` removes sensor keys a change
// makes meaningless (a k-sigma threshold rule takes no fixed threshold).
// Messages about a key that came from the sensor cite the sensor file's line.
// A sensor section a command does not read (render reads no [centroid]) is
// not an error; a misspelt key in a section it reads still is.
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "starsim/scene/overrides.h"

namespace starsim::scene {

// The sections a sensor file may hold, and the one top-level key it may
// hold beside them (description).
const std::vector<std::string>& sensor_sections();

struct BuiltinSensor {
  std::string name;         // "hu2017": the scenario writes "builtin:hu2017"
  std::string file;         // where its text comes from, for messages
  std::string text;         // the TOML text (compiled in)
  std::string description;  // its `description`
};
const std::vector<BuiltinSensor>& builtin_sensors();
// The built-in sensor "builtin:NAME" (or NAME) names; nullptr when none.
const BuiltinSensor* find_builtin_sensor(const std::string& name);
// "\"builtin:hu2017\"" (", " between several), for messages and --help.
std::string builtin_sensor_names();

// What a scenario said about its sensor, for reports and run records.
struct SensorInfo {
  std::string name;         // as written ("builtin:hu2017", a path); empty: the scenario describes its own
  std::string description;  // the sensor file's `description`
  // The keys this scenario sets to other values than the sensor's, as
  // "detector.read_noise_e = 50.0 (sensor: 30.0)", "... (not set by the
  // sensor)" for a key the sensor leaves at its default, "... removed
  // (sensor: 132.6)" for sensor_unset and --unset.
  std::vector<std::string> changes;
  // One line for reports: "builtin:hu2017 (the seed's ...); changed here: ...".
  std::string summary() const;
};

// The sensor document `name` names (InputError at `where`: "WHERE: key
// 'sensor': reason" for an unknown built-in, a missing file or a file that
// is not a sensor). `base_dir` resolves a relative path; `file` receives its
// name for messages ("<builtin:hu2017>" or the path).
toml::table load_sensor_document(const std::string& name, const std::string& where, const std::string& base_dir,
                                 std::string& file);
// Its text, unchecked (the same errors for a sensor that cannot be found).
std::string read_sensor_text(const std::string& name, const std::string& where, const std::string& base_dir,
                             std::string& file);
// The text of the sensor a scenario's text names ("" when it names none):
// what fingerprints of a study hash beside the scenario's own text.
std::string named_sensor_text(const std::string& scenario_text, const std::string& file_name,
                              const std::string& base_dir);

// The sensor a `--set sensor=VALUE` value names (VALUE a TOML string or a
// bare word); InputError at `where` when it names none.
std::string sensor_named_by(const std::string& value, const std::string& where);

// Resolves the top-level `sensor` key of `doc` (the value an override in
// `overrides` gives it wins over the file's): merges the sensor's tables
// under the document's, records in `origins` where each merged node came
// from, and returns the top-level sections that came wholly from the sensor
// or equal the sensor's (which a command may leave unread: a run folder's
// merged scenario.toml reruns). Nothing happens without a `sensor` key.
std::set<const toml::node*> merge_sensor(toml::table& doc, Origins& origins, const std::string& file_name,
                                         const std::string& base_dir, const std::vector<Override>& overrides);

// The SensorInfo of a merged document (after the overrides): compares its
// keys with the sensor's.
SensorInfo describe_sensor(const toml::table& doc, const std::string& where, const std::string& base_dir);

}  // namespace starsim::scene
