// libFuzzer target: the micro-step scenario loader,
// starsim::experiments::parse_microstep_scenario (the base scenario tables
// plus [microstep], [[microstep.run]], [centroid], [compensation], [report]).
//
// Input: the text of a micro-step scenario TOML file. Expected failures are
// starsim::InputError; any other exception, crash, sanitizer report or hang
// is a finding. On success the target also checks what the loader promises:
// run names unique and valid, run(name) finds every run, runs moving along
// at least one axis.
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/experiments/microstep_scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  starsim::experiments::MicrostepScenario s;
  try {
    s = starsim::experiments::parse_microstep_scenario(text, "fuzz.toml", starsim_fuzz::empty_base_dir());
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  if (s.runs.empty()) starsim_fuzz::property_failed("accepted a micro-step scenario without runs", text);
  std::set<std::string> names;
  for (const auto& r : s.runs) {
    if (!names.insert(r.name).second) starsim_fuzz::property_failed("duplicate run name accepted", r.name);
    if (&s.run(r.name) != &r) starsim_fuzz::property_failed("run(name) finds another run", r.name);
    const auto a = starsim::experiments::run_axes(r);
    if (!a.x && !a.y) starsim_fuzz::property_failed("run moves along no axis", r.name);
  }
  if (s.microstep.positions < 3) starsim_fuzz::property_failed("fewer than 3 positions accepted", text);
  return 0;
}
