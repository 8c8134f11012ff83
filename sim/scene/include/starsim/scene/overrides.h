#pragma once
// Overrides of scenario keys from the command line (`--set KEY=VALUE`),
// applied to the parsed TOML document before the normal loader runs, so an
// override is validated exactly like the key written in the file (same
// ranges, same "did you mean", same "not read by" for a whole section).
//
// KEY is a dotted path; a segment may select an element of an array of
// tables by index or by the value of one of its keys:
//   psf.sigma_px                           a key (tables on the way are created)
//   psf.quadrature.order                   a key of a sub-table
//   star[0].electrons                      the first [[star]]
//   microstep.run[name=edge_x].tilt_deg    the [[microstep.run]] whose name is edge_x
// VALUE is a TOML value (1.5, 3, true, "text", [1, 2]); anything that does
// not parse as one is taken as a string, so --set psf.model=airy works.
//
// Messages about an overridden key name the override instead of FILE:LINE,
// e.g. "--set psf.sigma_px=1e300: key 'psf.sigma_px': ...".
#include <map>
#include <string>
#include <vector>

#include <toml++/toml.h>

namespace starsim::scene {

struct Override {
  std::string key;    // dotted path with optional [i] / [field=value] selectors
  std::string value;  // the text after '='
  bool unset = false; // remove the key instead (`--unset KEY`, sweep.unset)
  // How the user gave it, when not as --set/--unset: a front end's own option
  // for the key ("--frames 3", Python's "frames=3"), named in messages.
  std::string label{};
  std::string origin() const {
    if (!label.empty()) return label;
    return unset ? "--unset " + key : "--set " + key + "=" + value;
  }
};

// "KEY=VALUE" -> Override; InputError "--set 'ARG': ..." when malformed.
Override parse_override(const std::string& arg);

// Node -> the override that set it (for messages); ParamTable takes it.
using Origins = std::map<const toml::node*, std::string>;

// `--unset KEY` removes a key the file sets (e.g. microstep.electrons, to give
// microstep.peak_full_scale instead); InputError when the key is not there.
Override parse_unset(const std::string& key);

// Applies the overrides in order (a later one wins). InputError
// "--set KEY=VALUE: reason" for a selector that matches nothing, a path
// through a value that is not a table, or a key that is missing after a selector.
Origins apply_overrides(toml::table& doc, const std::vector<Override>& overrides);
// The same, on top of `origins` (nodes an override replaces or removes, and
// everything under them, are forgotten).
void apply_overrides(toml::table& doc, const std::vector<Override>& overrides, Origins& origins);

// The document as TOML text (what a run records when overrides were applied),
// after a one-line comment `header` (default: "the scenario with the command
// line's --set overrides applied").
std::string to_toml_text(const toml::table& doc, const std::string& header = "");

// The commands' own options for scenario keys, declared once for every front
// end: `starsim render --frames 3` and pystarsim's run("render", frames=3)
// are both the override scene.frames=3, labelled as given, so the loader
// checks them like the key in a file and the recorded scenario holds them.
struct KeyOption {
  const char* command;  // render, starmap, attitude
  const char* name;     // the option without "--" (CLI) = the keyword (Python)
  const char* key;      // the scenario key it sets
  bool list;            // a comma-separated list on the command line -> a TOML array of strings
  const char* help;
};
const std::vector<KeyOption>& key_options();
// The override of `o` with the value as given (CLI text; a list is split at
// commas), named `label` in messages. InputError for an empty list entry.
Override key_option_override(const KeyOption& o, const std::string& value, const std::string& label);

}  // namespace starsim::scene
