// libFuzzer target: the sweep loader, starsim::study::parse_sweep (the [sweep]
// section, its axes and lists, and the base scenario), then plan_sweep for
// sweeps of at most 64 points (every point's scenario loaded and validated).
//
// Expected failures are starsim::InputError; anything else is a finding. An
// accepted sweep must plan at least one task, with unique task ids.
#include <cstddef>
#include <cstdint>
#include <set>
#include <string>

#include "fuzz_common.h"
#include "starsim/core/error.h"
#include "starsim/study/sweep.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  starsim::study::SweepPlan plan;
  try {
    const auto spec = starsim::study::parse_sweep(text, "fuzz.toml", starsim_fuzz::empty_base_dir());
    std::size_t points = 1;  // planning loads every point: keep runs fast
    for (const auto& a : spec.axes) points = spec.mode == starsim::study::SweepMode::Zip ? a.values.size() : points * a.values.size();
    if (points > 64) return 0;
    plan = starsim::study::plan_sweep(spec);
  } catch (const starsim::InputError& e) {
    starsim_fuzz::note(e.what());
    return 0;
  }
  starsim_fuzz::note("accepted");
  if (plan.tasks.empty()) starsim_fuzz::property_failed("an accepted sweep plans no task", text);
  std::set<std::string> ids;
  for (const auto& t : plan.tasks)
    if (!ids.insert(t.id).second) starsim_fuzz::property_failed("two tasks share an id", t.id);
  return 0;
}
