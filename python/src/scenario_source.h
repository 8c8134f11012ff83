#pragma once
// Source: where a Python Scenario's text comes from (TOML text, a file, a
// dict, or an embedded default) and its overrides. Each command's loader
// parses it as `starsim COMMAND` would, so validation and messages are the
// command line's.
#include <string>
#include <vector>

#include "starsim/attitude/attitude_mc.h"
#include "starsim/calibrate/calibrate.h"
#include "starsim/experiments/microstep_scenario.h"
#include "starsim/scene/overrides.h"
#include "starsim/scene/scenario.h"
#include "starsim/starmap/starmap.h"
#include "starsim/study/fieldgrid.h"
#include "starsim/study/sweep.h"

namespace pystarsim {

struct Source {
  enum class Origin { Text, File, Default };
  Origin origin = Origin::Text;
  std::string text;       // the TOML text (a file's content, once read)
  std::string name;       // file name in messages: the path, "<string>", "<dict>", "<default>"
  std::string base_dir = ".";  // relative paths in the scenario resolve against it
  std::string path;       // Origin::File: the path as given
  std::string command;    // Origin::Default: the command whose embedded scenario this is
  std::vector<starsim::scene::Override> overrides;
};

// The commands with a scenario, in the CLI's terms.
inline const std::vector<std::string>& commands() {
  static const std::vector<std::string> c{"render", "microstep", "fieldgrid", "starmap", "attitude", "calibrate", "sweep"};
  return c;
}

// The embedded scenario of `starsim COMMAND` (ValueError for a command without one).
Source scenario_default(const std::string& command);

// Each command's loader on a source: the embedded default (Origin::Default of
// that command), the file by its path, or the text with its name and folder.
starsim::scene::Scenario load_render(const Source& s);
starsim::experiments::MicrostepScenario load_microstep(const Source& s);
starsim::study::FieldGridScenario load_fieldgrid(const Source& s);
starsim::starmap::StarmapScenario load_starmap(const Source& s);
starsim::attitude::AttitudeMcScenario load_attitude(const Source& s);
starsim::calibrate::CalibrationSpec load_calibrate(const Source& s);
starsim::study::SweepSpec load_sweep(const Source& s);

}  // namespace pystarsim
